//! Occupancy maps as small PNG images inlined in the page (`data:` URIs): a 40 × 40 map
//! is a few hundred bytes as PNG and would be 1,600 SVG rectangles.

use base64::Engine;

/// One cell's colour.
pub type Rgba = [u8; 4];

/// A `data:image/png;base64,…` URI of a `width` × `height` image, rows top to bottom.
pub fn data_uri(width: usize, height: usize, pixels: &[Rgba]) -> String {
    assert_eq!(pixels.len(), width * height, "one colour per pixel");
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, width as u32, height as u32);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Best);
        // Writing into a Vec cannot fail for a well-formed header and a full image.
        let mut writer = encoder.write_header().expect("PNG header into memory");
        writer
            .write_image_data(pixels.as_flattened())
            .expect("PNG data into memory");
    }
    format!(
        "data:image/png;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_map_round_trips_through_its_data_uri() {
        let pixels: Vec<Rgba> = (0..6).map(|k| [k * 40, 0, 255 - k * 40, 255]).collect();
        let uri = data_uri(3, 2, &pixels);
        let encoded = uri.strip_prefix("data:image/png;base64,").unwrap();
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(encoded)
            .unwrap();
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut decoded = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut decoded).unwrap();
        assert_eq!((info.width, info.height), (3, 2));
        assert_eq!(&decoded[..info.buffer_size()], pixels.as_flattened());
    }
}
