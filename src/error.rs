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

/// Returns `Ok(())` when `value` is finite and `lo < value` (or `lo <= value` with `inclusive`)
/// and `value <= hi`; otherwise an [`Error::InvalidParameter`].
pub(crate) fn check_range(
    name: &'static str,
    value: f32,
    lo: f32,
    lo_inclusive: bool,
    hi: f32,
    expected: &'static str,
) -> Result<(), Error> {
    let above = if lo_inclusive {
        value >= lo
    } else {
        value > lo
    };
    if value.is_finite() && above && value <= hi {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name,
            value: value as f64,
            expected,
        })
    }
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
    for v in c {
        check_range(name, v, 0.0, true, 1.0, "colour components in [0, 1]")?;
    }
    Ok(())
}
