//! A scan of free-text fields (score-sheet notes) for what looks like personal data:
//! e-mail addresses, phone numbers, dates, and names after a title. It flags; it does not
//! prove absence. Notes never enter a release either way.

/// What each suspicious stretch of `text` looks like ("an e-mail address", …).
pub fn scan_free_text(text: &str) -> Vec<&'static str> {
    let mut hits = Vec::new();
    let words: Vec<&str> = text.split_whitespace().collect();
    if words.iter().any(|w| looks_like_email(w)) {
        hits.push("an e-mail address");
    }
    let without_dates: Vec<&str> = words
        .iter()
        .copied()
        .filter(|w| !looks_like_date(w))
        .collect();
    if looks_like_phone(&without_dates.join(" ")) {
        hits.push("a phone number");
    }
    if words.iter().any(|w| looks_like_date(w)) || mentions_month_day(&words) {
        hits.push("a date");
    }
    if names_a_person(&words) {
        hits.push("a name");
    }
    hits
}

fn trim_punctuation(w: &str) -> &str {
    w.trim_matches(|c: char| !c.is_alphanumeric() && c != '@' && c != '/' && c != '-' && c != '.')
}

fn looks_like_email(word: &str) -> bool {
    let w = trim_punctuation(word);
    match w.split_once('@') {
        Some((user, domain)) => {
            !user.is_empty()
                && domain.contains('.')
                && !domain.starts_with('.')
                && !domain.ends_with('.')
        }
        None => false,
    }
}

/// Eight or more digits in a run of digits, spaces, dots, dashes, parentheses and `+`.
fn looks_like_phone(text: &str) -> bool {
    let mut digits = 0;
    for c in text.chars() {
        if c.is_ascii_digit() {
            digits += 1;
            if digits >= 8 {
                return true;
            }
        } else if !matches!(c, ' ' | '-' | '.' | '(' | ')' | '+') {
            digits = 0;
        }
    }
    false
}

/// 2024-03-04, 04/03/2024, 4.3.24 and the like.
fn looks_like_date(word: &str) -> bool {
    let w = trim_punctuation(word);
    for sep in ['-', '/', '.'] {
        let parts: Vec<&str> = w.split(sep).collect();
        if parts.len() == 3
            && parts
                .iter()
                .all(|p| !p.is_empty() && p.len() <= 4 && p.chars().all(|c| c.is_ascii_digit()))
        {
            let lengths: Vec<usize> = parts.iter().map(|p| p.len()).collect();
            return lengths[0] == 4 || lengths[2] == 4 || lengths[2] == 2;
        }
    }
    false
}

const MONTHS: [&str; 12] = [
    "january",
    "february",
    "march",
    "april",
    "may",
    "june",
    "july",
    "august",
    "september",
    "october",
    "november",
    "december",
];

fn mentions_month_day(words: &[&str]) -> bool {
    words.windows(2).any(|w| {
        let (a, b) = (
            trim_punctuation(w[0]).to_lowercase(),
            trim_punctuation(w[1]).to_lowercase(),
        );
        let is_month =
            |s: &str| s.len() >= 3 && MONTHS.iter().any(|m| m.starts_with(s) && (s.len() >= 3));
        let is_day = |s: &str| {
            !s.is_empty()
                && s.len() <= 4
                && s.trim_end_matches(|c: char| c.is_alphabetic())
                    .parse::<u32>()
                    .is_ok_and(|d| (1..=31).contains(&d))
        };
        (is_month(&a) && is_day(&b)) || (is_day(&a) && is_month(&b))
    })
}

const TITLES: [&str; 7] = ["mr", "mrs", "ms", "miss", "dr", "prof", "mx"];

/// A title followed by a capitalised word ("Dr Smith"), or "name:" followed by one.
fn names_a_person(words: &[&str]) -> bool {
    words.windows(2).any(|w| {
        let first = trim_punctuation(w[0]).trim_end_matches('.').to_lowercase();
        let next = trim_punctuation(w[1]);
        let capitalised = next.chars().next().is_some_and(char::is_uppercase);
        capitalised && (TITLES.contains(&first.as_str()) || w[0].to_lowercase().starts_with("name"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn personal_data_in_notes_is_flagged() {
        assert_eq!(
            scan_free_text("call ann.smith@clinic.org"),
            ["an e-mail address"]
        );
        assert_eq!(
            scan_free_text("phone +44 20 7946 0958 after"),
            ["a phone number"]
        );
        assert_eq!(scan_free_text("seen on 2024-03-04"), ["a date"]);
        assert_eq!(scan_free_text("born 04/03/1999"), ["a date"]);
        assert_eq!(scan_free_text("session moved to March 5"), ["a date"]);
        assert_eq!(scan_free_text("scored with Dr. Okafor present"), ["a name"]);
        assert_eq!(scan_free_text("Name: Jane"), ["a name"]);
    }

    #[test]
    fn ordinary_session_notes_pass() {
        for note in [
            "",
            "bands re-tensioned between trials",
            "participant asked for a short rest",
            "item 7 repeated twice, score 2",
            "may need longer rest",
        ] {
            assert!(
                scan_free_text(note).is_empty(),
                "{note}: {:?}",
                scan_free_text(note)
            );
        }
    }
}
