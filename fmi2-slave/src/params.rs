//! A plant's parameter-range errors (not FMI, shared by the plant crates):
//! [`ParamError`] names the variable, the value and the requirement, and is
//! the text of the fmi2Error log line an out-of-range write gets.

use std::fmt;

/// A parameter outside its range (or not finite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamError {
    /// The FMI variable name, e.g. `"Ixx"`.
    pub name: &'static str,
    /// The rejected value.
    pub value: f64,
    /// The violated requirement, e.g. `"> 0"`.
    pub requirement: &'static str,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "parameter {} = {} is out of range: must be {}",
            self.name, self.value, self.requirement
        )
    }
}

impl std::error::Error for ParamError {}

/// `Ok` when `ok` holds and `value` is finite, else the [`ParamError`] for
/// `name` = `value` and `requirement`.
pub fn require(
    ok: bool,
    name: &'static str,
    value: f64,
    requirement: &'static str,
) -> Result<(), ParamError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ParamError {
            name,
            value,
            requirement,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_value_names_the_variable_and_the_requirement() {
        assert!(require(true, "J", 1.0, "> 0").is_ok());
        let e = require(false, "J", -1.0, "> 0").unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter J = -1 is out of range: must be > 0"
        );
        assert!(
            require(true, "J", f64::NAN, "> 0").is_err(),
            "NaN is refused"
        );
    }
}
