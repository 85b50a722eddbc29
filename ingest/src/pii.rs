//! The guard on free text: what in a sessions.csv reason, a score-sheet note or a
//! study.toml text looks like personal data — e-mail addresses, phone numbers, dates,
//! street addresses, and people's names (after a title or a word that introduces one, or,
//! in the operators' short texts, as two capitalised words). It flags; it does not prove
//! absence (docs/raw-study.md says what to write instead).

/// How closely to read a text for people's names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Text {
    /// What an operator types: a session's reason, a score-sheet note. Two capitalised
    /// words in a row ("Maria Lopez") count as a name too.
    Note,
    /// The study's own prose (study.toml), where capitalised titles ("Action Research Arm
    /// Test") are usual: only names after a title or an introducing word count.
    Prose,
}

/// What each suspicious stretch of a note looks like ("an e-mail address", …).
pub fn scan_free_text(text: &str) -> Vec<&'static str> {
    scan(text, Text::Note)
}

/// What each suspicious stretch of `text` looks like, read as `kind`.
pub fn scan(text: &str, kind: Text) -> Vec<&'static str> {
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
    if looks_like_street_address(&words) {
        hits.push("a street address");
    }
    if names_a_person(&words) || (kind == Text::Note && two_capitalised_words(&words)) {
        hits.push("a person's name");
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

/// Words after which a capitalised word is someone's name ("contact: Okafor", "OT Jane").
const INTRODUCERS: [&str; 10] = [
    "name",
    "named",
    "called",
    "contact",
    "ot",
    "therapist",
    "clinician",
    "nurse",
    "rater",
    "physio",
];

/// A title or an introducing word followed by a capitalised word ("Dr Smith", "Name: Jane").
fn names_a_person(words: &[&str]) -> bool {
    words.windows(2).any(|w| {
        let first = trim_punctuation(w[0]).trim_end_matches('.').to_lowercase();
        let next = trim_punctuation(w[1]);
        let capitalised = next.chars().next().is_some_and(char::is_uppercase);
        capitalised
            && (TITLES.contains(&first.as_str())
                || INTRODUCERS.contains(&first.as_str())
                || first.starts_with("name"))
    })
}

/// A word such as `Maria`: a capital, then two or more lower-case letters.
fn is_capitalised_name(word: &str) -> bool {
    let w = word.trim_matches(|c: char| !c.is_alphabetic());
    let mut letters = w.chars();
    letters.next().is_some_and(char::is_uppercase)
        && w.chars().count() >= 3
        && letters.all(char::is_lowercase)
        && !MONTHS.contains(&w.to_lowercase().as_str())
}

/// Two capitalised words in a row ("Maria Lopez"), the first not ending a clause and the
/// second not a street word ("Baker Street" is an address's).
fn two_capitalised_words(words: &[&str]) -> bool {
    words.windows(2).any(|w| {
        let clause_ends = w[0].ends_with(['.', ':', ';', ',', '!', '?']);
        let street = STREET_WORDS.contains(&trim_punctuation(w[1]).to_lowercase().as_str());
        !clause_ends && !street && is_capitalised_name(w[0]) && is_capitalised_name(w[1])
    })
}

const STREET_WORDS: [&str; 12] = [
    "street",
    "st",
    "road",
    "rd",
    "avenue",
    "ave",
    "lane",
    "ln",
    "drive",
    "boulevard",
    "way",
    "strasse",
];

/// A house number before a street name ("12 Baker Street", "4 Elm Rd").
fn looks_like_street_address(words: &[&str]) -> bool {
    words.windows(3).any(|w| {
        let number = trim_punctuation(w[0]);
        let street = trim_punctuation(w[2]).trim_end_matches('.').to_lowercase();
        (1..=5).contains(&number.len())
            && number.chars().next().is_some_and(|c| c.is_ascii_digit())
            && number.chars().all(|c| c.is_ascii_alphanumeric())
            && is_capitalised_name(w[1])
            && STREET_WORDS.contains(&street.as_str())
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
        assert_eq!(
            scan_free_text("scored with Dr. Okafor present"),
            ["a person's name"]
        );
        assert_eq!(scan_free_text("Name: Jane"), ["a person's name"]);
        assert_eq!(scan_free_text("OT Jane rescored"), ["a person's name"]);
        assert_eq!(
            scan_free_text("Maria Lopez felt dizzy"),
            ["a person's name"]
        );
        assert_eq!(
            scan_free_text("lives at 12 Baker Street"),
            ["a street address"]
        );
    }

    #[test]
    fn a_reason_with_a_clinicians_name_a_phone_and_an_email_names_each() {
        let reason = "excluded after a fall; Dr Hana Okafor (ext 555 0199 2231, \
                      h.okafor@clinic.example) advised stopping";
        assert_eq!(
            scan_free_text(reason),
            ["an e-mail address", "a phone number", "a person's name"]
        );
    }

    #[test]
    fn the_studys_prose_may_use_capitalised_titles() {
        let label = "Action Research Arm Test, grasp subtest";
        assert!(scan(label, Text::Prose).is_empty());
        assert_eq!(scan(label, Text::Note), ["a person's name"]);
        assert_eq!(
            scan("contact Okafor for access", Text::Prose),
            ["a person's name"]
        );
    }

    #[test]
    fn ordinary_session_notes_pass() {
        for note in [
            "",
            "bands re-tensioned between trials",
            "participant asked for a short rest",
            "item 7 repeated twice, score 2",
            "may need longer rest",
            "technical error: skeleton asset lost its calibration during the take; take discarded",
            "Band slipped. Retaken in March",
            "C2 excluded: Motive crashed",
        ] {
            assert!(
                scan_free_text(note).is_empty(),
                "{note}: {:?}",
                scan_free_text(note)
            );
        }
    }
}
