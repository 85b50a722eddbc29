#!/usr/bin/env python3
"""Rewrites an MCAP take with zstd- and lz4-compressed chunks (python mcap), so that the
`mcap` fuzz target starts from compressed chunks as well as the plain ones synth writes.

usage: fuzz_seeds_mcap.py TAKE.mcap OUT_DIR
"""
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer


def rewrite(take, out, compression):
    with open(take, "rb") as f, open(out, "wb") as o:
        reader = make_reader(f)
        writer = Writer(o, compression=compression, chunk_size=4096)
        writer.start()
        schemas, channels = {}, {}
        for schema, channel, message in reader.iter_messages():
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                               schemas[schema.id], channel.metadata)
            writer.add_message(channels[channel.id], message.log_time, message.data, message.publish_time,
                               message.sequence)
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, record.metadata)
        writer.finish()


def main():
    take, out_dir = Path(sys.argv[1]), Path(sys.argv[2])
    for name, compression in [("zstd", CompressionType.ZSTD), ("lz4", CompressionType.LZ4)]:
        rewrite(take, out_dir / f"{take.stem}_{name}.mcap", compression)


if __name__ == "__main__":
    main()
