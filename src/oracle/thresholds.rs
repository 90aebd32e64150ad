//! Pass / warn / fail: idiff's pixel thresholds and per-metric limits, and
//! the verdict they give.

use std::cmp::Ordering;
use std::fmt;

use super::metrics::Metrics;
use super::text::fmt_g;
use crate::error::{Error, Result};

/// idiff's default failure and warning thresholds.
pub const IDIFF_DEFAULT_THRESHOLD: f64 = 1e-6;

/// The outcome of a comparison, as idiff prints it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verdict {
    /// Within every threshold (or none was given).
    Pass,
    /// Over a warning threshold only.
    Warning,
    /// Over a failure threshold or a metric limit.
    Failure,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Pass => "PASS",
            Verdict::Warning => "WARNING",
            Verdict::Failure => "FAILURE",
        })
    }
}

/// OpenImageIO idiff's pass / warn / fail rules, with its defaults.
///
/// A pixel is over a threshold when any channel's absolute difference is
/// greater than it. The verdict is `FAILURE` when more than
/// `allow_failures` pixels are over `fail` and either more than
/// `fail_percent` % of the compared pixels are, or `max_abs > hard_fail`.
/// Otherwise it is `WARNING` when more than `warn_percent` % of the pixels
/// are over `warn` or `max_abs > hard_warn`, and `PASS` else.
///
/// idiff 2.4 and later skip the warning test whenever no more than
/// `allow_failures` pixels fail (so a difference over `warn` but under
/// `fail` prints `PASS`); phongref applies it as idiff documents it and as
/// idiff 2.3 did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdiffThresholds {
    /// `-fail`: the failure threshold per channel.
    pub fail: f64,
    /// `-failpercent`: the share of pixels (percent) allowed over `fail`.
    pub fail_percent: f64,
    /// `-hardfail`: fail if the maximum error exceeds this.
    pub hard_fail: f64,
    /// `-warn`: the warning threshold per channel.
    pub warn: f64,
    /// `-warnpercent`: the share of pixels (percent) allowed over `warn`.
    pub warn_percent: f64,
    /// `-hardwarn`: warn if the maximum error exceeds this.
    pub hard_warn: f64,
    /// `-allowfailures`: this many pixels may fail by any amount.
    pub allow_failures: u64,
}

impl Default for IdiffThresholds {
    fn default() -> Self {
        IdiffThresholds {
            fail: IDIFF_DEFAULT_THRESHOLD,
            fail_percent: 0.0,
            hard_fail: f64::INFINITY,
            warn: IDIFF_DEFAULT_THRESHOLD,
            warn_percent: 0.0,
            hard_warn: f64::INFINITY,
            allow_failures: 0,
        }
    }
}

/// idiff's options as a user gives them, each `None` when not given
/// (`compare --fail 0.02 --failpercent 0.5`, or the same keywords from
/// Python).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IdiffOptions {
    /// `-fail`.
    pub fail: Option<f64>,
    /// `-failpercent`.
    pub fail_percent: Option<f64>,
    /// `-hardfail`.
    pub hard_fail: Option<f64>,
    /// `-warn`.
    pub warn: Option<f64>,
    /// `-warnpercent`.
    pub warn_percent: Option<f64>,
    /// `-hardwarn`.
    pub hard_warn: Option<f64>,
    /// `-allowfailures`.
    pub allow_failures: Option<u64>,
}

impl IdiffOptions {
    /// The thresholds these options ask for, idiff's way: none at all when
    /// no option is given (the comparison only measures), else the given
    /// values with idiff's defaults for the rest.
    pub fn thresholds(&self) -> Option<IdiffThresholds> {
        let o = self;
        let given = o.fail.is_some()
            || o.fail_percent.is_some()
            || o.hard_fail.is_some()
            || o.warn.is_some()
            || o.warn_percent.is_some()
            || o.hard_warn.is_some()
            || o.allow_failures.is_some();
        let d = IdiffThresholds::default();
        given.then(|| IdiffThresholds {
            fail: o.fail.unwrap_or(d.fail),
            fail_percent: o.fail_percent.unwrap_or(d.fail_percent),
            hard_fail: o.hard_fail.unwrap_or(d.hard_fail),
            warn: o.warn.unwrap_or(d.warn),
            warn_percent: o.warn_percent.unwrap_or(d.warn_percent),
            hard_warn: o.hard_warn.unwrap_or(d.hard_warn),
            allow_failures: o.allow_failures.unwrap_or(d.allow_failures),
        })
    }
}

impl IdiffThresholds {
    pub(super) fn verdict(
        &self,
        over_fail: u64,
        over_warn: u64,
        max_abs: f64,
        pixels: u64,
    ) -> Verdict {
        let share = |percent: f64| percent / 100.0 * pixels as f64;
        let failed = over_fail > self.allow_failures
            && (over_fail as f64 > share(self.fail_percent) || max_abs > self.hard_fail);
        if failed {
            Verdict::Failure
        } else if over_warn as f64 > share(self.warn_percent) || max_abs > self.hard_warn {
            Verdict::Warning
        } else {
            Verdict::Pass
        }
    }

    /// Checks that every threshold is a number >= 0 and every share a
    /// percentage.
    pub(crate) fn validate(&self) -> Result<()> {
        let values = [
            ("fail", self.fail),
            ("hardfail", self.hard_fail),
            ("warn", self.warn),
            ("hardwarn", self.hard_warn),
        ];
        for (name, v) in values {
            if v.is_nan() || v < 0.0 {
                return Err(Error::Usage(format!(
                    "the `{name}` threshold must be a number >= 0, not {v}"
                )));
            }
        }
        for (name, v) in [
            ("failpercent", self.fail_percent),
            ("warnpercent", self.warn_percent),
        ] {
            if !(0.0..=100.0).contains(&v) {
                return Err(Error::Usage(format!(
                    "`{name}` must be in [0, 100], not {v}"
                )));
            }
        }
        Ok(())
    }
}

/// A metric by its JSON name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// `rmse`.
    Rmse,
    /// `mae`.
    Mae,
    /// `max_abs`.
    MaxAbs,
    /// `psnr` (higher is better).
    Psnr,
    /// `mean_rel`.
    MeanRel,
    /// `flip_mean`.
    FlipMean,
}

impl Metric {
    /// Every metric, in report order.
    pub const ALL: [Metric; 6] = [
        Metric::Rmse,
        Metric::Mae,
        Metric::MaxAbs,
        Metric::Psnr,
        Metric::MeanRel,
        Metric::FlipMean,
    ];

    /// The JSON key and command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Rmse => "rmse",
            Metric::Mae => "mae",
            Metric::MaxAbs => "max_abs",
            Metric::Psnr => "psnr",
            Metric::MeanRel => "mean_rel",
            Metric::FlipMean => "flip_mean",
        }
    }

    /// True for PSNR, a similarity: larger values are better.
    pub(crate) fn higher_is_better(self) -> bool {
        self == Metric::Psnr
    }

    /// The value of this metric in `m`.
    pub fn of(self, m: &Metrics) -> f64 {
        match self {
            Metric::Rmse => m.rmse,
            Metric::Mae => m.mae,
            Metric::MaxAbs => m.max_abs,
            Metric::Psnr => m.psnr,
            Metric::MeanRel => m.mean_rel,
            Metric::FlipMean => m.flip_mean,
        }
    }

    fn parse(name: &str) -> Result<Metric> {
        Metric::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                let names: Vec<_> = Metric::ALL.iter().map(|m| m.name()).collect();
                Error::Usage(format!(
                    "unknown metric `{name}`: expected one of {}",
                    names.join(", ")
                ))
            })
    }
}

/// A metric tolerance: the image fails when the metric is worse than
/// `value` (above it for an error, below it for PSNR).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limit {
    /// What is limited.
    pub metric: Metric,
    /// The worst value that still passes.
    pub value: f64,
}

impl Limit {
    /// Parses `METRIC=VALUE`: the worst value of an error metric
    /// (`below = false`: fail above it) or of `psnr` (`below = true`: fail
    /// below it).
    pub fn parse(spec: &str, below: bool) -> Result<Limit> {
        let (name, value) = spec
            .split_once('=')
            .ok_or_else(|| Error::Usage(format!("expected METRIC=VALUE, not `{spec}`")))?;
        let metric = Metric::parse(name.trim())?;
        let value: f64 = value
            .trim()
            .parse()
            .map_err(|_| Error::Usage(format!("{name}: `{value}` is not a number")))?;
        if value.is_nan() {
            return Err(Error::Usage(format!("{name}: the value is NaN")));
        }
        match (metric.higher_is_better(), below) {
            (true, false) => Err(Error::Usage(
                "psnr grows as images agree: its limit is a lower bound".into(),
            )),
            (false, true) => Err(Error::Usage(format!(
                "{name} is an error, lower is better: its limit is an upper bound"
            ))),
            _ => Ok(Limit { metric, value }),
        }
    }

    /// True when `m` breaks this limit (a NaN metric breaks every limit).
    pub(crate) fn broken_by(&self, m: &Metrics) -> bool {
        let worse = if self.metric.higher_is_better() {
            Ordering::Less
        } else {
            Ordering::Greater
        };
        self.metric
            .of(m)
            .partial_cmp(&self.value)
            .is_none_or(|o| o == worse)
    }
}

/// Pass / fail criteria. With none (the default) a comparison only measures.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Thresholds {
    /// idiff's pixel thresholds, when any idiff option was given.
    pub idiff: Option<IdiffThresholds>,
    /// Metric limits.
    pub limits: Vec<Limit>,
}

impl Thresholds {
    /// Adds a limit: fail when `metric` is worse than `value`.
    pub fn limit(mut self, metric: Metric, value: f64) -> Self {
        self.limits.push(Limit { metric, value });
        self
    }

    /// True when nothing can fail.
    pub fn is_empty(&self) -> bool {
        self.idiff.is_none() && self.limits.is_empty()
    }

    /// The pixel thresholds counted in `over_fail` and `over_warn`: idiff's
    /// (or its defaults).
    pub(super) fn pixel(&self) -> IdiffThresholds {
        self.idiff.unwrap_or_default()
    }
}

/// Sets the verdict and the broken limits.
pub(super) fn decide(m: &mut Metrics, thresholds: &Thresholds) {
    let mut verdict = match &thresholds.idiff {
        Some(t) => t.verdict(m.over_fail, m.over_warn, m.max_abs, m.pixels),
        None => Verdict::Pass,
    };
    m.broken = thresholds
        .limits
        .iter()
        .filter(|l| l.broken_by(m))
        .map(|l| {
            let (worse, within) = if l.metric.higher_is_better() {
                ("<", ">=")
            } else {
                (">", "<=")
            };
            let name = l.metric.name();
            let value = fmt_g(l.value, 6);
            let got = fmt_g(l.metric.of(m), 6);
            format!("{name} {got} {worse} {value} (limit: {name} {within} {value})")
        })
        .collect();
    if !m.broken.is_empty() {
        verdict = Verdict::Failure;
    }
    m.verdict = verdict;
    m.checked = !thresholds.is_empty();
}
