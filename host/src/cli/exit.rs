//! Exit codes and one-line failures with advice on what to do next.

use std::process::ExitCode;

use helmsman_host::client::{Error, LinkError};
use helmsman_host::explain;
use helmsman_host::serial::OpenError;

/// The exit codes, documented in `--help` and the README.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Code {
    /// Success.
    Ok = 0,
    /// Bad usage, an unreadable file or an invalid script.
    Usage = 1,
    /// The device (or the host, holding to the device's limits) refused.
    Refused = 2,
    /// The link failed: no port, busy port, no reply, disconnected, silent.
    Link = 3,
    /// The device speaks another protocol version.
    Version = 4,
    /// A fault latched during a run.
    Fault = 5,
    /// The simulator is missing or failed.
    Simulator = 6,
    /// Stopped from another terminal (`helmsman stop`) after a controlled
    /// ramp-down.
    Stopped = 7,
    /// Stopped by SIGHUP after a controlled ramp-down.
    Hangup = 129,
    /// Stopped by SIGINT (Ctrl-C) after a controlled ramp-down.
    Interrupted = 130,
    /// Stopped by SIGTERM after a controlled ramp-down.
    Terminated = 143,
}

impl From<Code> for ExitCode {
    fn from(c: Code) -> ExitCode {
        ExitCode::from(c as u8)
    }
}

/// A failure: what to print and how to exit.
#[derive(Debug)]
pub struct Failure {
    /// The exit code.
    pub code: Code,
    /// One line (several for a script with several errors).
    pub message: String,
}

/// Why a port another helmsman holds does not answer, and what reaches
/// the device meanwhile: the same words on a pty and over TCP.
pub fn held(port: &str) -> String {
    format!(
        "held by another helmsman (`run`, `set` or `monitor`); `helmsman stop`, `estop`, \
         `status` and `monitor` with --port {port} reach the device through it, or wait for it \
         to end"
    )
}

impl Failure {
    /// A failure with `code` and `message`.
    pub fn new(code: Code, message: impl Into<String>) -> Failure {
        Failure {
            code,
            message: message.into(),
        }
    }

    /// A client error on `port`, with advice.
    pub fn client(port: &str, e: Error) -> Failure {
        match e {
            Error::Refused(r) | Error::Rejected(r) => {
                let limit = explain::limit_name(&r)
                    .map(|l| format!(" (limit {l})"))
                    .unwrap_or_default();
                Failure::new(
                    Code::Refused,
                    format!("refused: {}{limit}", explain::nack(&r)),
                )
            }
            Error::VersionMismatch { device, host } => Failure::new(
                Code::Version,
                format!("the device on {port} speaks protocol version {device}, this helmsman speaks {host}; update the firmware or helmsman so both match"),
            ),
            // A server that serves one host at a time (`hil-sim serve` on
            // TCP) leaves a second one unanswered: if a helmsman holds the
            // port, its control socket answers, and that is the reason.
            Error::Link(LinkError::Timeout { request: "Hello", .. })
                if std::os::unix::net::UnixStream::connect(
                    helmsman_host::control::socket_path(port),
                )
                .is_ok() =>
            {
                Failure::new(Code::Link, format!("no answer from {port}: it is {}", held(port)))
            }
            Error::Link(LinkError::Timeout { request: "Hello", .. }) => Failure::new(
                Code::Link,
                format!("no answer from {port}: is a helmsman device on this port and powered? (`helmsman ports` lists the ports)"),
            ),
            Error::Link(LinkError::Silent(d)) => Failure::new(
                Code::Link,
                format!("the device on {port} went silent (nothing for {:.1} s); its watchdog ramps the coils down on its own; check the link, then `helmsman status --port {port}`", d.as_secs_f64()),
            ),
            Error::Link(l @ LinkError::Timeout { .. }) => Failure::new(
                Code::Link,
                format!("{l}; check the link, then `helmsman status --port {port}`"),
            ),
            Error::Link(l) => Failure::new(
                Code::Link,
                format!("{l} on {port}; check the cable and that the device is powered, then retry"),
            ),
            other => Failure::new(Code::Link, format!("{other}")),
        }
    }

    /// A port that would not open.
    pub fn open(e: OpenError) -> Failure {
        Failure::new(Code::Link, e.to_string())
    }
}
