//! The harness's typed errors, each carrying the offending path or name, and
//! the FMI status type.

use std::fmt;
use std::path::PathBuf;

use crate::logger::LogMessages;

/// An `fmi2Status` value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Status {
    /// fmi2OK
    Ok,
    /// fmi2Warning
    Warning,
    /// fmi2Discard
    Discard,
    /// fmi2Error
    Error,
    /// fmi2Fatal
    Fatal,
    /// fmi2Pending
    Pending,
    /// A value outside the enum (a broken FMU).
    Invalid(i32),
}

impl Status {
    /// From the C enum's integer value.
    pub fn from_raw(raw: i32) -> Self {
        match raw {
            0 => Status::Ok,
            1 => Status::Warning,
            2 => Status::Discard,
            3 => Status::Error,
            4 => Status::Fatal,
            5 => Status::Pending,
            other => Status::Invalid(other),
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Status::Ok => f.write_str("fmi2OK"),
            Status::Warning => f.write_str("fmi2Warning"),
            Status::Discard => f.write_str("fmi2Discard"),
            Status::Error => f.write_str("fmi2Error"),
            Status::Fatal => f.write_str("fmi2Fatal"),
            Status::Pending => f.write_str("fmi2Pending"),
            Status::Invalid(v) => write!(f, "invalid fmi2Status {v}"),
        }
    }
}

/// The status as the ABI of `function` names it (`fmi3Error` for an fmi3*
/// call).
fn status_of(function: &str, status: Status) -> String {
    let s = status.to_string();
    if function.starts_with("fmi3") {
        s.replace("fmi2", "fmi3")
    } else {
        s
    }
}

/// Everything that can go wrong when loading or driving an FMU.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The .fmu is not a zip archive (or a broken one).
    #[error("{path}: not an FMU (not a valid zip archive: {message})")]
    NotAZip {
        /// The .fmu.
        path: PathBuf,
        /// What the zip reader said.
        message: String,
    },
    /// The archive has no modelDescription.xml at its root.
    #[error("{path}: no modelDescription.xml in the archive")]
    NoModelDescription {
        /// The .fmu.
        path: PathBuf,
    },
    /// modelDescription.xml is not well-formed or misses required content.
    #[error("{path}: malformed modelDescription.xml: {message}")]
    MalformedXml {
        /// The .fmu or XML file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// fmiVersion is neither "2.0" nor "3.x".
    #[error("{path}: fmiVersion is \"{version}\", only FMI 2.0 and 3.0 are supported")]
    UnsupportedFmiVersion {
        /// The .fmu or XML file.
        path: PathBuf,
        /// The declared version.
        version: String,
    },
    /// An FMI 3.0 feature the importer does not support (no Co-Simulation
    /// interface, clocks).
    #[error("{path}: {what}")]
    Unsupported3 {
        /// The .fmu or XML file.
        path: PathBuf,
        /// What it is, in one line.
        what: String,
    },
    /// The FMU has no CoSimulation element (e.g. Model Exchange only).
    #[error("{path}: the FMU does not support Co-Simulation (no <CoSimulation> element)")]
    NoCoSimulation {
        /// The .fmu or XML file.
        path: PathBuf,
    },
    /// `binaries/<platform>/<modelIdentifier>.<ext>` is missing.
    #[error("{fmu}: no binary for platform {platform}: {expected} is not in the archive")]
    MissingBinary {
        /// The .fmu.
        fmu: PathBuf,
        /// The platform folder (e.g. linux64).
        platform: String,
        /// The path expected inside the archive.
        expected: String,
    },
    /// The shared library could not be loaded.
    #[error("{path}: cannot load the FMU binary: {message}")]
    LoadLibrary {
        /// The extracted library.
        path: PathBuf,
        /// The loader's message.
        message: String,
    },
    /// A required fmi2* function is not exported by the binary.
    #[error("{path}: missing symbol {symbol}")]
    MissingSymbol {
        /// The library.
        path: PathBuf,
        /// The function name.
        symbol: String,
    },
    /// fmi2Instantiate returned NULL.
    #[error("fmi2Instantiate returned NULL for instance '{instance}' of {model}: {log}")]
    InstantiateFailed {
        /// The model name.
        model: String,
        /// The requested instance name.
        instance: String,
        /// What the FMU logged meanwhile.
        log: LogMessages,
    },
    /// The FMU declares canBeInstantiatedOnlyOncePerProcess="true" and an
    /// instance of it is alive in this process.
    #[error(
        "{model} can be instantiated only once per process \
         (canBeInstantiatedOnlyOncePerProcess=\"true\"): instance '{live}' is still alive, \
         so '{instance}' was not created"
    )]
    OncePerProcess {
        /// The model name.
        model: String,
        /// The requested instance name.
        instance: String,
        /// The instance that is alive.
        live: String,
    },
    /// No variable of that name in the model description.
    #[error("unknown variable '{name}' in {model}")]
    UnknownVariable {
        /// The name asked for.
        name: String,
        /// The model name.
        model: String,
    },
    /// A variable was used with a type it does not have (e.g. a String set
    /// to a number), or a value does not fit the type.
    #[error("variable '{name}': {message}")]
    WrongType {
        /// The variable.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// An fmi2* / fmi3* call returned Discard, Error, Fatal or (2.0) Pending.
    #[error(
        "{function} returned {} in instance '{instance}': {log}{}",
        status_of(function, *status),
        silent_hint(*.logging_on, .log)
    )]
    Call {
        /// The function name (e.g. "fmi2DoStep").
        function: &'static str,
        /// The status it returned.
        status: Status,
        /// The instance name.
        instance: String,
        /// The messages the FMU logged since the last call that failed.
        log: LogMessages,
        /// Whether the instance's loggingOn was on (fmi2Instantiate, then
        /// fmi2SetDebugLogging): an FMU that logged nothing with it off may
        /// log its errors only with it on (pythonfmu does).
        logging_on: bool,
    },
    /// The FMU does not export an optional function (e.g. FMU state
    /// handling) that was called.
    #[error("{model}: the FMU does not provide {function}")]
    Unsupported {
        /// The model name.
        model: String,
        /// The function.
        function: &'static str,
    },
    /// An argument is invalid (lengths differ, a state from another
    /// instance, a bad input table, ...).
    #[error("{0}")]
    InvalidArgument(String),
}

/// Shorthand.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// For a failed call the FMU said nothing about while loggingOn was off:
/// where its reason may be. (pythonfmu's binary logs nothing, not even the
/// Python exception that made a call fail with fmi2Fatal, unless loggingOn
/// is on; the FMI standard leaves it to the FMU.)
fn silent_hint(logging_on: bool, log: &LogMessages) -> &'static str {
    if logging_on || !log.0.is_empty() {
        ""
    } else {
        " (loggingOn was off: some FMUs, pythonfmu's among them, log even their \
         errors only with it on; retry with InstanceOptions::logging_on, \
         `RSDDPG_FMU_LOG=1` in rsddpg)"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logger::LogMessage;

    fn call(log: Vec<LogMessage>, logging_on: bool) -> String {
        Error::Call {
            function: "fmi2DoStep",
            status: Status::Fatal,
            instance: "i".into(),
            log: LogMessages(log),
            logging_on,
        }
        .to_string()
    }

    #[test]
    fn a_silent_failure_with_logging_off_says_to_turn_it_on() {
        let msg = call(Vec::new(), false);
        assert!(
            msg.contains("(the FMU logged nothing) (loggingOn was off"),
            "{msg}"
        );
        assert!(msg.contains("InstanceOptions::logging_on"), "{msg}");
        assert!(!call(Vec::new(), true).contains("loggingOn"));
        let logged = vec![LogMessage {
            instance: "i".into(),
            status: Status::Error,
            category: "logStatusError".into(),
            message: "why".into(),
        }];
        assert!(!call(logged, false).contains("loggingOn"));
    }
}
