//! A verify report in the forms CI systems show on a pull request: GitHub Actions
//! workflow commands (one `::error` annotation per problem) and a JUnit XML report (one
//! test case per release file, failing with that file's problems).

use crate::verify::VerifyReport;
use std::fmt::Write;

/// One `::error file=…,title=…::message` line per problem, then a `::notice` verdict.
pub fn github_annotations(report: &VerifyReport) -> String {
    let mut out = String::new();
    for problem in &report.problems {
        let _ = writeln!(
            out,
            "::error file={},title=datagrace verify::{}",
            escape_property(&format!("{}/{}", report.release, problem.file)),
            escape_data(&problem.to_string())
        );
    }
    let verdict = if report.passed() {
        "verified"
    } else {
        "failed"
    };
    let _ = writeln!(
        out,
        "::notice title=datagrace verify::{} {verdict}: {} files, {} problems",
        escape_data(&report.release),
        report.files_checked,
        report.problems.len()
    );
    out
}

/// GitHub's escaping of a workflow command's message.
fn escape_data(text: &str) -> String {
    text.replace('%', "%25")
        .replace('\r', "%0D")
        .replace('\n', "%0A")
}

/// GitHub's escaping of a workflow command's property value.
fn escape_property(text: &str) -> String {
    escape_data(text).replace(':', "%3A").replace(',', "%2C")
}

/// A JUnit report: suite `datagrace verify <release>`, one test case per file the release
/// lists (and per unlisted file found), failing with the problems that name it.
pub fn junit_xml(report: &VerifyReport) -> String {
    let mut files: Vec<&str> = report.files.iter().map(String::as_str).collect();
    for problem in &report.problems {
        if !files.contains(&problem.file.as_str()) {
            files.push(&problem.file);
        }
    }
    let failing = files
        .iter()
        .filter(|f| report.problems.iter().any(|p| p.file == **f))
        .count();
    let mut xml = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let suite = format!("datagrace verify {}", report.release);
    let _ = writeln!(
        xml,
        "<testsuites name=\"datagrace verify\" tests=\"{}\" failures=\"{failing}\">",
        files.len()
    );
    let _ = writeln!(
        xml,
        "  <testsuite name=\"{}\" tests=\"{}\" failures=\"{failing}\" errors=\"0\" skipped=\"0\">",
        escape_xml(&suite),
        files.len()
    );
    for file in files {
        let problems: Vec<String> = report
            .problems
            .iter()
            .filter(|p| p.file == file)
            .map(|p| p.to_string())
            .collect();
        let _ = write!(
            xml,
            "    <testcase classname=\"{}\" name=\"{}\"",
            escape_xml(&report.release),
            escape_xml(file)
        );
        if problems.is_empty() {
            xml.push_str("/>\n");
            continue;
        }
        xml.push_str(">\n");
        let _ = writeln!(
            xml,
            "      <failure message=\"{}\" type=\"verify\">{}</failure>",
            escape_xml(&problems[0]),
            escape_xml(&problems.join("\n"))
        );
        xml.push_str("    </testcase>\n");
    }
    xml.push_str("  </testsuite>\n</testsuites>\n");
    xml
}

fn escape_xml(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::{Problem, ProblemKind};

    fn report(problems: &[(ProblemKind, &str)]) -> VerifyReport {
        VerifyReport {
            release: "rel".into(),
            version: Some("1.0.0".into()),
            manifest_sha256: None,
            files: vec!["manifest.json".into(), "grid.parquet".into()],
            files_checked: 1,
            bytes_checked: 10,
            signature: crate::signature::SignatureStatus::Unsigned,
            problems: problems
                .iter()
                .map(|&(kind, message)| Problem::new("grid.parquet", kind, message))
                .collect(),
        }
    }

    #[test]
    fn each_problem_is_an_annotation_on_its_file() {
        let text = github_annotations(&report(&[(
            ProblemKind::Checksum,
            "SHA-256 a differs, 50%\nx",
        )]));
        let first = text.lines().next().unwrap();
        assert_eq!(
            first,
            "::error file=rel/grid.parquet,title=datagrace verify::grid.parquet: SHA-256 a differs, 50%25%0Ax"
        );
        assert!(text.contains("::notice title=datagrace verify::rel failed"));
    }

    #[test]
    fn a_file_with_problems_is_a_failing_test_case() {
        let xml = junit_xml(&report(&[(
            ProblemKind::Table,
            "3 rows, the manifest says <4>",
        )]));
        assert!(xml.contains("tests=\"2\" failures=\"1\""), "{xml}");
        assert!(xml.contains("<testcase classname=\"rel\" name=\"manifest.json\"/>"));
        assert!(xml.contains("message=\"grid.parquet: 3 rows, the manifest says &lt;4&gt;\""));
    }

    #[test]
    fn a_missing_signature_is_a_failing_test_case_and_an_annotation_of_its_own() {
        let mut r = report(&[]);
        r.problems.push(Problem::new(
            "manifest.json.minisig",
            ProblemKind::Signature,
            "missing: the release is not signed",
        ));
        let xml = junit_xml(&r);
        assert!(xml.contains("tests=\"3\" failures=\"1\""), "{xml}");
        assert!(xml.contains("name=\"manifest.json.minisig\""), "{xml}");
        let text = github_annotations(&r);
        assert!(
            text.starts_with("::error file=rel/manifest.json.minisig,"),
            "{text}"
        );
    }
}
