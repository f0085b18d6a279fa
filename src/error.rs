//! The crate's error type: every constructor, setter and [`step`](crate::FluidWorld::step)
//! reports bad input as a value instead of panicking or spreading NaN.

use std::fmt;

/// Everything that can go wrong when building or stepping a fluid.
///
/// Each variant carries enough context for a message the user can act on;
/// [`Display`](fmt::Display) renders it.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// A parameter or argument is NaN, infinite or outside its documented range.
    InvalidParameter {
        /// Name of the field or argument, as spelled in the API (`"interaction_radius"`).
        name: &'static str,
        /// The offending value (one component for vectors).
        value: f64,
        /// The accepted range, in words.
        expected: &'static str,
    },
    /// A particle's position or velocity is NaN or infinite at the start of a step.
    /// The step was not run; the state is untouched.
    NonFiniteState {
        /// Index of the first offending particle.
        particle: usize,
        /// `"position"`, `"velocity"` or `"temperature"`.
        field: &'static str,
    },
    /// A particle's position or velocity is beyond
    /// [`MAX_STATE_MAGNITUDE`](crate::MAX_STATE_MAGNITUDE) (its temperature beyond
    /// [`MAX_TEMPERATURE_MAGNITUDE`](crate::MAX_TEMPERATURE_MAGNITUDE)) at the start of a step, where
    /// products in the step could overflow f32. The step was not run; the state is
    /// untouched.
    StateOutOfRange {
        /// Index of the first offending particle.
        particle: usize,
        /// `"position"`, `"velocity"` or `"temperature"`.
        field: &'static str,
        /// The largest component, in absolute value.
        value: f32,
    },
    /// A request would take the particle count past [`MAX_PARTICLES`](crate::MAX_PARTICLES).
    TooManyParticles {
        /// The particle count the request would have produced.
        requested: u64,
        /// The limit.
        max: usize,
    },
    /// Memory for the request could not be reserved.
    OutOfMemory {
        /// The number of particles that could not be stored.
        particles: usize,
    },
    /// An index passed to a removal is not a particle.
    IndexOutOfRange {
        /// The offending index.
        index: usize,
        /// The number of particles.
        len: usize,
    },
    /// The GPU reported a failure (device lost, buffer map failed); the message is wgpu's.
    Gpu(String),
    /// Loaded data (for example a reference series of [`accuracy`](crate::accuracy)) is
    /// malformed.
    InvalidData {
        /// The 1-based line of the offending record.
        line: usize,
        /// What was expected there, in words.
        expected: &'static str,
    },
    /// A saved world (feature `serde`) does not describe a valid world: a field out of
    /// range, columns of different lengths, springs between particles that do not exist.
    InvalidSnapshot {
        /// The offending part, as named in the saved data (`"particles.vel"`).
        what: &'static str,
        /// What was expected of it, in words.
        expected: &'static str,
    },
    /// Two slices that must have one entry per particle differ in length.
    LengthMismatch {
        /// Name of the argument, as spelled in the API (`"colors"`).
        name: &'static str,
        /// The length it must have.
        expected: usize,
        /// The length it has.
        actual: usize,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidParameter {
                name,
                value,
                expected,
            } => write!(f, "invalid `{name}` = {value}: expected {expected}"),
            Error::NonFiniteState { particle, field } => write!(
                f,
                "particle {particle} has a non-finite {field}; the step was not run. \
                 Fix or remove that particle (e.g. `remove_indices(&[{particle}])`)"
            ),
            Error::StateOutOfRange {
                particle,
                field,
                value,
            } => {
                let limit = if *field == "temperature" {
                    "±1e9 K (MAX_TEMPERATURE_MAGNITUDE)"
                } else {
                    "±1e12 (MAX_STATE_MAGNITUDE)"
                };
                write!(
                    f,
                    "particle {particle} has a {field} component of {value}, beyond {limit}; \
                     the step was not run. Bring it back or remove it"
                )
            }
            Error::TooManyParticles { requested, max } => write!(
                f,
                "request would make {requested} particles, more than the limit of {max}; \
                 use a larger spacing or a smaller region"
            ),
            Error::OutOfMemory { particles } => {
                write!(f, "could not reserve memory for {particles} more particles")
            }
            Error::IndexOutOfRange { index, len } => {
                write!(
                    f,
                    "particle index {index} is out of range (there are {len} particles)"
                )
            }
            Error::Gpu(message) => write!(f, "GPU error: {message}"),
            Error::InvalidData { line, expected } => {
                write!(f, "malformed data on line {line}: expected {expected}")
            }
            Error::InvalidSnapshot { what, expected } => {
                write!(f, "invalid saved world: `{what}` must be {expected}")
            }
            Error::LengthMismatch {
                name,
                expected,
                actual,
            } => write!(
                f,
                "`{name}` has {actual} entries, expected {expected} (one per particle)"
            ),
        }
    }
}

impl std::error::Error for Error {}

/// The valid values of one `f32` parameter: finite, above `min` (or at it, with
/// `min_inclusive`) and at most `max`, with the `expected` text of the
/// [`Error::InvalidParameter`] that refuses any other value.
///
/// Write one with [`range!`], which derives `expected` from the same bound literals as the
/// check, so each range is written once and its message cannot drift from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Range {
    /// Lower bound.
    pub min: f32,
    /// Whether `min` itself is valid.
    pub min_inclusive: bool,
    /// Upper bound, always valid itself (`f32::MAX`: any finite value).
    pub max: f32,
    /// The accepted range, in words ([`Error::InvalidParameter::expected`]).
    pub expected: &'static str,
}

impl Range {
    /// `[min, max]`.
    pub const fn closed(min: f32, max: f32, expected: &'static str) -> Self {
        Self {
            min,
            min_inclusive: true,
            max,
            expected,
        }
    }

    /// `(min, max]`.
    pub const fn left_open(min: f32, max: f32, expected: &'static str) -> Self {
        Self {
            min_inclusive: false,
            ..Self::closed(min, max, expected)
        }
    }

    /// Every finite value above `min`.
    pub const fn above(min: f32, expected: &'static str) -> Self {
        Self::left_open(min, f32::MAX, expected)
    }

    /// Whether `value` is in the range (never when it is NaN or infinite).
    pub fn contains(&self, value: f32) -> bool {
        let above = if self.min_inclusive {
            value >= self.min
        } else {
            value > self.min
        };
        value.is_finite() && above && value <= self.max
    }

    /// `Ok(())` when `value` is in the range; otherwise an [`Error::InvalidParameter`] with
    /// `name`, `value` and this range's `expected` text.
    pub fn check(&self, name: &'static str, value: f32) -> Result<(), Error> {
        if self.contains(value) {
            Ok(())
        } else {
            Err(Error::InvalidParameter {
                name,
                value: value as f64,
                expected: self.expected,
            })
        }
    }
}

/// A [`Range`] whose `expected` text is built from its bounds, at compile time:
///
/// - `range!("a stiffness" in closed(0, 1e12))`: `[0, 1e12]`, "a stiffness in [0, 1e12]";
/// - `range!("a fraction of h" in left_open(0, 1))`: `(0, 1]`, "a fraction of h in (0, 1]";
/// - `range!("a finite radius" in above(0))`: every finite value `> 0`, "a finite radius > 0".
///
/// The bounds are numeric literals (an integer literal is read as `f32`). An optional
/// trailing note is appended in parentheses: `range!("a fraction" in closed(0, 1), "1: the
/// most")` expects "a fraction in [0, 1] (1: the most)".
macro_rules! range {
    ($what:literal in closed($lo:literal, $hi:literal) $(, $note:literal)?) => {
        $crate::error::Range::closed(
            $lo as f32,
            $hi as f32,
            concat!(
                $what, " in [", stringify!($lo), ", ", stringify!($hi), "]"
                $(, " (", $note, ")")?
            ),
        )
    };
    ($what:literal in left_open($lo:literal, $hi:literal) $(, $note:literal)?) => {
        $crate::error::Range::left_open(
            $lo as f32,
            $hi as f32,
            concat!(
                $what, " in (", stringify!($lo), ", ", stringify!($hi), "]"
                $(, " (", $note, ")")?
            ),
        )
    };
    ($what:literal in above($lo:literal) $(, $note:literal)?) => {
        $crate::error::Range::above(
            $lo as f32,
            concat!($what, " > ", stringify!($lo) $(, " (", $note, ")")?),
        )
    };
}
pub(crate) use range;

/// Returns `Ok(())` when `value` is finite and `lo < value` (or `lo <= value` with
/// `lo_inclusive`) and `value <= hi`; otherwise an [`Error::InvalidParameter`] with
/// `expected`. New code writes a [`Range`] with [`range!`] instead.
pub(crate) fn check_range(
    name: &'static str,
    value: f32,
    lo: f32,
    lo_inclusive: bool,
    hi: f32,
    expected: &'static str,
) -> Result<(), Error> {
    let range = if lo_inclusive {
        Range::closed(lo, hi, expected)
    } else {
        Range::left_open(lo, hi, expected)
    };
    range.check(name, value)
}

/// Checks that both components of `v` are finite.
pub(crate) fn check_finite_vec(name: &'static str, v: glam::Vec2) -> Result<(), Error> {
    for c in [v.x, v.y] {
        if !c.is_finite() {
            return Err(Error::InvalidParameter {
                name,
                value: c as f64,
                expected: "a finite vector",
            });
        }
    }
    Ok(())
}

/// Checks that both components of a particle's position or velocity are finite and
/// within [`MAX_STATE_MAGNITUDE`](crate::MAX_STATE_MAGNITUDE).
pub(crate) fn check_state_vec(name: &'static str, v: glam::Vec2) -> Result<(), Error> {
    check_finite_vec(name, v)?;
    let m = v.abs().max_element();
    if m > crate::MAX_STATE_MAGNITUDE {
        return Err(Error::InvalidParameter {
            name,
            value: m as f64,
            expected: "components within ±1e12 (MAX_STATE_MAGNITUDE)",
        });
    }
    Ok(())
}

/// Checks that every component of a linear RGBA colour is in `[0, 1]`.
pub(crate) fn check_color(name: &'static str, c: [f32; 4]) -> Result<(), Error> {
    const COMPONENT: Range = range!("colour components" in closed(0, 1));
    for v in c {
        COMPONENT.check(name, v)?;
    }
    Ok(())
}
