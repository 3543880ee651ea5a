//! A device (or a simulated rig, `hil-sim serve --tcp ADDR`) reached over
//! TCP: `--port tcp://HOST:PORT`. The protocol's frames travel as they do
//! on a serial line; only the opening differs.

use std::time::Duration;

use tokio::net::TcpStream;

use crate::serial::OpenError;

/// The prefix of a port that is a TCP address.
pub const SCHEME: &str = "tcp://";

/// How long a connection may take to open: a host that does not answer in
/// this time is not going to.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

/// The `HOST:PORT` of a `tcp://HOST:PORT` port, or `None` for a serial port.
pub fn address(port: &str) -> Option<&str> {
    port.strip_prefix(SCHEME)
}

/// Connects to `addr` (`HOST:PORT`); `port` is the port as given, for
/// messages. Frames are small and each waits for its answer, so Nagle's
/// delay is turned off.
pub async fn open(port: &str, addr: &str) -> Result<TcpStream, OpenError> {
    let other = |reason: String| OpenError::Other {
        port: port.to_owned(),
        reason,
    };
    let Some((host, number)) = addr.rsplit_once(':') else {
        return Err(other(format!(
            "{addr:?} has no port number; write it as {SCHEME}HOST:PORT, e.g. {SCHEME}127.0.0.1:7000"
        )));
    };
    if host.is_empty() || number.parse::<u16>().map_or(true, |n| n == 0) {
        return Err(other(format!(
            "{addr:?} is not HOST:PORT with a port from 1 to 65535, e.g. {SCHEME}127.0.0.1:7000"
        )));
    }
    let stream = match tokio::time::timeout(CONNECT_TIMEOUT, TcpStream::connect(addr)).await {
        Err(_) => {
            return Err(other(format!(
                "no answer from {addr} within {} s; check the address and the network",
                CONNECT_TIMEOUT.as_secs()
            )))
        }
        Ok(Err(e)) if e.kind() == std::io::ErrorKind::ConnectionRefused => {
            return Err(other(format!(
                "nothing listens on {addr} (connection refused); is the device (or `hil-sim serve --tcp {addr}`) running?"
            )))
        }
        Ok(Err(e)) => return Err(other(e.to_string())),
        Ok(Ok(s)) => s,
    };
    stream.set_nodelay(true).map_err(|e| other(e.to_string()))?;
    Ok(stream)
}
