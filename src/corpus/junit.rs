//! Directory comparisons as JUnit XML, which GitHub Actions (through the
//! usual reporter actions), GitLab (`artifacts:reports:junit`) and Jenkins
//! (`junit`) show as test results: one suite, one test case a pair, named
//! by its relative path; a failure carries the comparison's report (the
//! metric lines) or the reason there is none; the reference, the image,
//! the verdict and the heatmap are properties of the case.

use std::path::Path;
use std::time::Duration;

use quick_junit::{NonSuccessKind, Property, Report, TestCase, TestCaseStatus, TestSuite};

use super::compare_dir::Case;
use crate::error::{Error, Result};

/// The test suite's name, and the class name of every case.
pub const SUITE: &str = "phongref compare";

/// The JUnit XML of `cases`.
pub fn junit_xml(cases: &[Case]) -> Result<String> {
    let mut suite = TestSuite::new(SUITE);
    suite.add_test_cases(cases.iter().map(test_case));
    let mut report = Report::new(SUITE);
    report.add_test_suite(suite);
    report
        .to_string()
        .map_err(|e| Error::Internal(format!("JUnit encoding: {e}")))
}

/// Writes the JUnit XML of `cases` to `path`, atomically.
pub fn write_junit(path: &Path, cases: &[Case]) -> Result<()> {
    let xml = junit_xml(cases)?;
    crate::film::write_atomic(path, |w| std::io::Write::write_all(w, xml.as_bytes()))
}

fn test_case(case: &Case) -> TestCase {
    let status = if case.failed() {
        let mut s = TestCaseStatus::non_success(NonSuccessKind::Failure);
        match &case.result {
            Ok(m) => s.set_message(m.verdict.to_string()).set_type("threshold"),
            Err(why) => s
                .set_message(why.as_str())
                .set_type("missing or unreadable"),
        };
        s.set_description(case.report());
        s
    } else {
        TestCaseStatus::success()
    };
    let mut t = TestCase::new(case.name.as_str(), status);
    t.set_classname(SUITE.replace(' ', "."));
    t.set_time(Duration::from_secs_f64(case.seconds.max(0.0)));
    let path = |p: &Path| p.display().to_string();
    t.add_property(Property::new("reference", path(&case.reference)));
    t.add_property(Property::new("image", path(&case.image)));
    t.add_property(Property::new("verdict", case.verdict().to_string()));
    if let Some(h) = &case.heatmap {
        t.add_property(Property::new("heatmap", path(h)));
    }
    if !case.failed() {
        t.set_system_out(case.report());
    }
    t
}
