//! Collects the messages an FMU sends to its logger callback.
//!
//! The FMU calls the variadic C shim (csrc/logger_shim.c), which formats the
//! printf-style message and calls [`sink`] with the finished text and the
//! `ctx` pointer stored in [`LogEnv`]. Each instance owns one `LogEnv` (boxed,
//! so its address is fixed while the FMU holds it as componentEnvironment);
//! messages accumulate there (bounded) until the importer takes them, e.g. to
//! attach them to an error.

use std::collections::VecDeque;
use std::ffi::CStr;
use std::fmt;
use std::os::raw::{c_char, c_int, c_void};
use std::sync::Mutex;

use crate::error::Status;

/// At most this many messages are kept per instance; older ones are dropped
/// (an FMU with debug logging on can log every step).
pub const MAX_MESSAGES: usize = 1000;

/// One message from an FMU's logger.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogMessage {
    /// The instance name the FMU passed.
    pub instance: String,
    /// The status the FMU passed (fmi2OK, fmi2Error, ...).
    pub status: Status,
    /// The category the FMU passed (e.g. "logStatusError").
    pub category: String,
    /// The formatted message.
    pub message: String,
}

impl fmt::Display for LogMessage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{}] {}", self.category, self.message)
    }
}

/// A list of log messages, displayed as `"; "`-separated text (or nothing).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LogMessages(pub Vec<LogMessage>);

impl fmt::Display for LogMessages {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return write!(f, "(the FMU logged nothing)");
        }
        for (i, m) in self.0.iter().enumerate() {
            if i > 0 {
                write!(f, "; ")?;
            }
            write!(f, "{m}")?;
        }
        Ok(())
    }
}

/// Where the messages of one instance go.
#[derive(Debug, Default)]
pub struct LogBuffer {
    messages: Mutex<VecDeque<LogMessage>>,
    /// Echo every message to stderr as it arrives
    /// ([`InstanceOptions::echo_log`](crate::InstanceOptions::echo_log)).
    echo: bool,
}

impl LogBuffer {
    fn push(&self, m: LogMessage) {
        if self.echo {
            eprintln!("fmu[{}] {:?} {m}", m.instance, m.status);
        }
        let mut q = self.messages.lock().unwrap_or_else(|p| p.into_inner());
        if q.len() == MAX_MESSAGES {
            q.pop_front();
        }
        q.push_back(m);
    }

    /// Removes and returns every message collected so far.
    pub fn take(&self) -> Vec<LogMessage> {
        let mut q = self.messages.lock().unwrap_or_else(|p| p.into_inner());
        q.drain(..).collect()
    }
}

/// The componentEnvironment handed to the FMU; layout shared with the C shim.
#[repr(C)]
pub struct LogEnv {
    sink: unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char),
    ctx: *mut c_void,
    buffer: LogBuffer,
    /// The instance's name: FMI 3.0's callback does not pass it.
    instance: String,
}

impl LogEnv {
    /// A boxed environment whose `ctx` points at its own buffer; `echo`
    /// also prints every message to stderr as it arrives.
    pub fn new(echo: bool) -> Box<Self> {
        let mut env = Box::new(LogEnv {
            sink,
            ctx: std::ptr::null_mut(),
            buffer: LogBuffer {
                messages: Mutex::new(VecDeque::new()),
                echo,
            },
            instance: String::new(),
        });
        env.ctx = &env.buffer as *const LogBuffer as *mut c_void;
        env
    }

    /// The collected messages.
    pub fn buffer(&self) -> &LogBuffer {
        &self.buffer
    }

    /// This environment for the FMI 3.0 instance `name` (its messages are
    /// tagged with it).
    pub fn named(mut self: Box<Self>, name: &str) -> Box<Self> {
        self.instance = name.to_owned();
        self
    }
}

/// The FMI 3.0 `fmi3LogMessageCallback`: the instance environment is the
/// instance's [`LogEnv`]; the message arrives formatted. Never unwinds.
pub unsafe extern "C" fn log_message3(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    let _ = std::panic::catch_unwind(|| {
        // SAFETY: env is a live LogEnv (the instance keeps the box until
        // after fmi3FreeInstance).
        let env = unsafe { &*(env as *const LogEnv) };
        env.buffer.push(LogMessage {
            instance: env.instance.clone(),
            status: Status::from_raw(status),
            category: lossy(category),
            message: lossy(message),
        });
    });
}

fn lossy(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: non-null; the FMU / the shim pass NUL-terminated strings that
        // live for the duration of the callback.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

/// Called by the C shim with the formatted message. Never unwinds.
unsafe extern "C" fn sink(
    ctx: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    if ctx.is_null() {
        return;
    }
    let _ = std::panic::catch_unwind(|| {
        // SAFETY: ctx is the LogBuffer inside a live LogEnv (the instance
        // keeps the box until after fmi2FreeInstance).
        let buffer = unsafe { &*(ctx as *const LogBuffer) };
        buffer.push(LogMessage {
            instance: lossy(instance),
            status: Status::from_raw(status),
            category: lossy(category),
            message: lossy(message),
        });
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variadic_message_is_formatted_by_the_shim() {
        let env = LogEnv::new(false);
        let p = &*env as *const LogEnv as *mut c_void;
        // SAFETY: p is a live LogEnv.
        unsafe { crate::ffi::rsddpg_harness_logger_selftest(p) };
        let msgs = env.buffer().take();
        assert_eq!(msgs.len(), 1);
        assert_eq!(msgs[0].message, "value k = -1.5 out of range [0, 10]");
        assert_eq!(msgs[0].category, "logStatusError");
        assert_eq!(msgs[0].instance, "selftest");
        assert_eq!(msgs[0].status, Status::Error);
        assert!(env.buffer().take().is_empty());
    }

    #[test]
    fn long_messages_are_not_truncated() {
        let env = LogEnv::new(false);
        let p = &*env as *const LogEnv as *mut c_void;
        let long = "x".repeat(5000);
        let c = std::ffi::CString::new(long.clone()).unwrap();
        // SAFETY: p is a live LogEnv; the format is "%s" with one string.
        unsafe {
            crate::ffi::rsddpg_harness_logger(
                p,
                c"i".as_ptr(),
                0,
                c"cat".as_ptr(),
                c"%s!".as_ptr(),
                c.as_ptr(),
            )
        };
        let msgs = env.buffer().take();
        assert_eq!(msgs[0].message, format!("{long}!"));
    }
}
