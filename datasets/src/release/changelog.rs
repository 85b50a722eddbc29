//! Semantic versions of releases and CHANGELOG.md. The bump a change requires:
//! **major** — a table removed or its schema changed, users removed, or a new release
//! format (readers of the old release break); **minor** — tables or users added (data
//! added); **patch** — the same tables and users with corrected values or sources. The
//! version given must be exactly the next one of the required kind.

use release_reader::diff::{required_bump, ReleaseDiff};
use schema::version::{Bump, Version};

/// Why a release's version is not the one its change since the previous release requires.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BumpError {
    #[error("the previous release's version `{0}` is not X.Y.Z")]
    PreviousNotSemver(String),
    #[error("nothing changed since {0}: same tables, users and sources; no release needed")]
    NothingChanged(Version),
    #[error(
        "--version {version} is the wrong bump: the change since {previous} is {} ({change}), \
         so the version must be {expected}",
        bump_name(*.bump)
    )]
    Wrong {
        version: Version,
        previous: Version,
        bump: Bump,
        expected: Version,
        /// What changed, in words.
        change: String,
    },
}

fn bump_name(bump: Bump) -> &'static str {
    match bump {
        Bump::Major => "major",
        Bump::Minor => "minor",
        Bump::Patch => "patch",
    }
}

/// The bump from `previous` to `version`, or why it is the wrong one.
pub fn check_bump(
    previous: &str,
    version: &Version,
    diff: &ReleaseDiff,
) -> Result<Bump, BumpError> {
    let prev = Version::parse(previous)
        .ok_or_else(|| BumpError::PreviousNotSemver(previous.to_string()))?;
    let bump = required_bump(diff).ok_or(BumpError::NothingChanged(prev))?;
    let expected = prev.next(bump);
    if *version != expected {
        return Err(BumpError::Wrong {
            version: *version,
            previous: prev,
            bump,
            expected,
            change: summary(diff),
        });
    }
    Ok(bump)
}

fn summary(diff: &ReleaseDiff) -> String {
    let mut parts = Vec::new();
    let mut note = |what: &str, items: &[String]| {
        if !items.is_empty() {
            parts.push(format!("{what} {}", items.join(", ")));
        }
    };
    note("tables removed:", &diff.tables_removed);
    note("new schema:", &diff.schema_changed);
    note("users removed:", &diff.users_removed);
    note("tables added:", &diff.tables_added);
    note("users added:", &diff.users_added);
    let changed: Vec<String> = diff.data_changed.iter().map(|c| c.table.clone()).collect();
    note("changed:", &changed);
    if parts.is_empty() {
        "raw sources changed".to_string()
    } else {
        parts.join("; ")
    }
}

/// The CHANGELOG entry of `version`, from its diff to the previous release.
pub fn entry(version: &Version, date: Option<&str>, diff: Option<&ReleaseDiff>) -> String {
    let heading = match date {
        Some(d) => format!("## {version} — {d}\n\n"),
        None => format!("## {version}\n\n"),
    };
    let body = match diff {
        None => "First release.\n".to_string(),
        Some(d) => {
            let bump = required_bump(d).map_or("no change", Bump::describe);
            format!(
                "Since {} ({bump}):\n{}\n",
                d.old_version,
                lines_after_title(d)
            )
        }
    };
    heading + &body
}

fn lines_after_title(diff: &ReleaseDiff) -> String {
    let text = diff.to_string();
    let mut lines: Vec<&str> = text.lines().skip(1).collect();
    lines.retain(|l| !l.is_empty());
    lines.join("\n")
}

const TITLE: &str = "# Changelog\n\n";

/// CHANGELOG.md: the new entry above the previous release's entries.
pub fn render(entry: &str, previous: Option<&str>) -> String {
    let earlier = previous
        .map(|p| p.strip_prefix(TITLE).unwrap_or(p).to_string())
        .unwrap_or_default();
    if earlier.is_empty() {
        format!("{TITLE}{entry}")
    } else {
        format!("{TITLE}{entry}\n{earlier}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_change() -> ReleaseDiff {
        ReleaseDiff {
            old_version: "1.2.3".into(),
            new_version: "?".into(),
            format_changed: false,
            source_changed: false,
            tables_added: vec![],
            tables_removed: vec![],
            schema_changed: vec![],
            data_changed: vec![],
            users_added: vec![],
            users_removed: vec![],
        }
    }

    fn v(text: &str) -> Version {
        Version::parse(text).unwrap()
    }

    #[test]
    fn versions_are_three_canonical_numbers() {
        assert_eq!(v("1.20.3").to_string(), "1.20.3");
        for bad in ["1.2", "1.2.3.4", "01.2.3", "1.x.3", "", "1..3", "-1.2.3"] {
            assert_eq!(Version::parse(bad), None, "{bad}");
        }
    }

    #[test]
    fn a_schema_change_needs_a_major_bump() {
        let mut d = no_change();
        d.schema_changed.push("frames".into());
        d.users_added.push("P12-C1".into());
        assert_eq!(required_bump(&d), Some(Bump::Major));
        assert_eq!(check_bump("1.2.3", &v("2.0.0"), &d), Ok(Bump::Major));
        let wrong = check_bump("1.2.3", &v("1.3.0"), &d).unwrap_err();
        assert!(matches!(wrong, BumpError::Wrong { expected, .. } if expected == v("2.0.0")));
        assert!(wrong.to_string().contains("must be 2.0.0"), "{wrong}");
    }

    #[test]
    fn added_users_need_a_minor_bump_and_corrections_a_patch() {
        let mut d = no_change();
        d.users_added.push("P12-C1".into());
        assert_eq!(check_bump("1.2.3", &v("1.3.0"), &d), Ok(Bump::Minor));
        assert!(check_bump("1.2.3", &v("2.0.0"), &d).is_err());
        let mut d = no_change();
        d.source_changed = true;
        assert_eq!(check_bump("1.2.3", &v("1.2.4"), &d), Ok(Bump::Patch));
        assert!(check_bump("1.2.3", &v("1.3.0"), &d).is_err());
    }

    #[test]
    fn no_change_is_no_release() {
        let e = check_bump("1.2.3", &v("1.2.4"), &no_change()).unwrap_err();
        assert_eq!(e, BumpError::NothingChanged(v("1.2.3")));
        assert!(
            e.to_string().starts_with("nothing changed since 1.2.3"),
            "{e}"
        );
    }

    #[test]
    fn the_changelog_keeps_earlier_entries_below_the_new_one() {
        let first = render(&entry(&v("1.0.0"), Some("2026-12-13"), None), None);
        assert_eq!(
            first,
            "# Changelog\n\n## 1.0.0 — 2026-12-13\n\nFirst release.\n"
        );
        let mut d = no_change();
        d.old_version = "1.0.0".into();
        d.users_added.push("P12-C1".into());
        let second = render(&entry(&v("1.1.0"), None, Some(&d)), Some(&first));
        assert_eq!(
            second,
            "# Changelog\n\n## 1.1.0\n\nSince 1.0.0 (minor: data added):\n- users added: \
             P12-C1\n\n## 1.0.0 — 2026-12-13\n\nFirst release.\n"
        );
    }
}
