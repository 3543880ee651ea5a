//! SIGINT, SIGTERM and SIGHUP while a command holds the rig: each asks for
//! a controlled stop (ramp-down, then the recording), a second one of any
//! kind for an emergency stop. Left to their default action they would end
//! the process at once, leaving the field on until the device's watchdog
//! noticed the silence.

use tokio::signal::unix::{signal, SignalKind};
use tokio::sync::watch;

use super::{Code, Failure};

/// A signal that asks a command to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// SIGINT: Ctrl-C.
    Interrupt,
    /// SIGTERM: a supervisor, `kill`, a shutdown.
    Terminate,
    /// SIGHUP: the terminal went away.
    Hangup,
}

impl Stop {
    /// The signal's name.
    pub fn name(self) -> &'static str {
        match self {
            Stop::Interrupt => "SIGINT (Ctrl-C)",
            Stop::Terminate => "SIGTERM",
            Stop::Hangup => "SIGHUP",
        }
    }

    /// The exit code of a command this signal stopped: 128 + its number,
    /// as a shell reports a process the signal ended.
    pub fn code(self) -> Code {
        match self {
            Stop::Interrupt => Code::Interrupted,
            Stop::Terminate => Code::Terminated,
            Stop::Hangup => Code::Hangup,
        }
    }
}

/// The stop signals received so far: how many, and the first.
#[derive(Clone)]
pub struct Signals {
    rx: watch::Receiver<(u32, Option<Stop>)>,
}

impl Signals {
    /// Takes over SIGINT, SIGTERM and SIGHUP for the rest of the process.
    /// Installed before the port is opened, so that no signal can end the
    /// process between the field going on and the handler being ready.
    pub fn install() -> Result<Signals, Failure> {
        let mut streams = Vec::new();
        for (kind, stop) in [
            (SignalKind::interrupt(), Stop::Interrupt),
            (SignalKind::terminate(), Stop::Terminate),
            (SignalKind::hangup(), Stop::Hangup),
        ] {
            let s = signal(kind).map_err(|e| {
                Failure::new(
                    Code::Usage,
                    format!(
                        "cannot handle {}: {e}; refusing to drive the rig without a way to stop it",
                        stop.name()
                    ),
                )
            })?;
            streams.push((s, stop));
        }
        let (tx, rx) = watch::channel((0u32, None));
        for (mut s, stop) in streams {
            let tx = tx.clone();
            tokio::spawn(async move {
                while s.recv().await.is_some() {
                    tx.send_modify(|(n, first)| {
                        *n += 1;
                        first.get_or_insert(stop);
                    });
                }
            });
        }
        Ok(Signals { rx })
    }

    /// The first stop signal, if one has arrived.
    pub fn first(&self) -> Option<Stop> {
        self.rx.borrow().1
    }

    /// How many stop signals have arrived.
    pub fn count(&self) -> u32 {
        self.rx.borrow().0
    }

    /// Resolves once `times` stop signals have arrived, with the first.
    pub async fn received(&self, times: u32) -> Stop {
        let mut rx = self.rx.clone();
        loop {
            if let (n, Some(first)) = *rx.borrow_and_update() {
                if n >= times {
                    return first;
                }
            }
            if rx.changed().await.is_err() {
                std::future::pending::<()>().await;
            }
        }
    }
}
