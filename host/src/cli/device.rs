//! Commands that talk to a device: `ports`, `info`, `status`, `run`, `set`,
//! `stop`, `estop`, `clear`.
//!
//! `run` and `set` hold the port and listen on its control socket
//! ([`helmsman_host::control`]); `stop`, `estop` and `status` ask the
//! holder there first, and open the port themselves when nobody holds it.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use super::output::{self, Existing, Recorder};
use super::signals::{Signals, Stop};
use super::{Code, Failure, PortArgs};
use helmsman_host::client::{Client, Error, Event, LinkError, Options, Stopped};
use helmsman_host::control::{self, MonitorSample, Reply, Request, Server};
use helmsman_host::gait::Program;
use helmsman_host::run::{self, Outcome, Progress, RunOptions, Sample};
use helmsman_host::{explain, plot, serial, tcp, text};
use helmsman_protocol::{Info, State, Status};
use indicatif::{ProgressBar, ProgressStyle};

/// Opens the port (a serial port, or `tcp://HOST:PORT`) and the session,
/// for a command that sets or stops fields: its heartbeat keeps them on
/// while it lives.
pub async fn connect(args: &PortArgs) -> Result<Client, Failure> {
    open_session(args, true).await
}

/// [`connect`] for a command that only reads the device (`info`,
/// `status`, `monitor`, a probe of its limits): it keeps no field on, so a
/// field whose command has gone ramps down however often it is looked at.
pub async fn connect_watching(args: &PortArgs) -> Result<Client, Failure> {
    open_session(args, false).await
}

async fn open_session(args: &PortArgs, keeps_fields: bool) -> Result<Client, Failure> {
    let line = open_line(args).await?;
    let options = Options {
        keeps_fields,
        ..options(args)
    };
    Client::connect(line, options)
        .await
        .map_err(|e| Failure::client(&args.port, e))
}

/// A serial port or a TCP connection: the client takes either.
trait Line: tokio::io::AsyncRead + tokio::io::AsyncWrite + Send + Unpin {}
impl<T: tokio::io::AsyncRead + tokio::io::AsyncWrite + Send + Unpin> Line for T {}

/// Opens the port: a serial port, or `tcp://HOST:PORT`.
async fn open_line(args: &PortArgs) -> Result<Box<dyn Line>, Failure> {
    Ok(match tcp::address(&args.port) {
        Some(addr) => Box::new(tcp::open(&args.port, addr).await.map_err(Failure::open)?),
        None => match serial::open(&args.port, args.baud) {
            Ok(port) => Box::new(port),
            Err(e) => return Err(busy(args, e).await),
        },
    })
}

/// The client's timing from the flags.
fn options(args: &PortArgs) -> Options {
    Options {
        timeout: Duration::from_millis(args.timeout_ms.max(1)),
        ..Options::default()
    }
}

/// Opens the port and sends the emergency stop before anything else
/// ([`Client::emergency_stop_first`]): no `Hello` comes first, and a device
/// of another protocol version stops too.
async fn emergency_stop_first(args: &PortArgs) -> Result<Stopped, Failure> {
    let line = open_line(args).await?;
    let stopped = Client::emergency_stop_first(line, options(args)).await;
    let port = text::printable(&args.port).into_owned();
    stopped.map_err(|e| match e {
        Error::VersionMismatch { device, host } => Failure::new(
            Code::Version,
            format!(
                "the device on {port} speaks protocol version {device} and refused the emergency \
                 stop of version {host} (its firmware predates emergency stops from any version): \
                 cut the coils with the rig's own switch"
            ),
        ),
        Error::Link(LinkError::Timeout { .. }) => Failure::new(
            Code::Link,
            format!(
                "no answer from {port} to the emergency stop: cut the coils with the rig's own \
                 switch, then check the link (`helmsman ports` lists the ports)"
            ),
        ),
        e => Failure::client(&args.port, e),
    })
}

/// How long a port found busy is watched for a helmsman's control socket.
/// A helmsman locks the port first and opens its socket only once the
/// device has answered (a monitor, once it has subscribed too): one that
/// started a moment earlier has no socket yet.
const SOCKET_WAIT: Duration = Duration::from_secs(2);

/// A port that would not open; when it is busy, whether a helmsman holds
/// it (its control socket answers within [`SOCKET_WAIT`]) or another
/// program.
async fn busy(args: &PortArgs, e: serial::OpenError) -> Failure {
    if !matches!(e, serial::OpenError::Busy(_)) {
        return Failure::open(e);
    }
    let port = text::printable(&args.port).into_owned();
    let socket = control::socket_path(&args.port);
    let deadline = tokio::time::Instant::now() + SOCKET_WAIT;
    let answers = loop {
        if std::os::unix::net::UnixStream::connect(&socket).is_ok() {
            break true;
        }
        if tokio::time::Instant::now() >= deadline {
            break false;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    Failure::new(
        Code::Link,
        if answers {
            format!("serial port {port} is {}", super::exit::held(&port))
        } else {
            format!(
                "serial port {port} is in use by another program, and no helmsman holds it (none \
                 answered on {} within {} s); close that program and retry",
                printable_path(&socket),
                SOCKET_WAIT.as_secs()
            )
        },
    )
}

/// Listens on the port's control socket while a command holds the port.
/// Without one the command still runs (signals still stop it), so a
/// failure is a warning.
fn listen(args: &PortArgs, client: &Arc<Client>, what: &str) -> Option<Server> {
    let holder = format!("helmsman {what} (pid {})", std::process::id());
    match Server::bind(&args.port, client.clone(), holder) {
        Ok(s) => Some(s),
        Err(e) => {
            note!(
                "warning: no control socket, so `helmsman stop` and `monitor` cannot reach this {what} \
                 from another terminal: {e}"
            );
            None
        }
    }
}

/// Resolves when a second terminal asked for a controlled stop.
async fn remote_stop(server: Option<&Server>) {
    match server {
        Some(s) => s.stop_asked().await,
        None => std::future::pending().await,
    }
}

/// Resolves when a second terminal sent an emergency stop.
async fn remote_estop(server: Option<&Server>) {
    match server {
        Some(s) => s.estop_asked().await,
        None => std::future::pending().await,
    }
}

/// Asks the helmsman holding the port, if one does, to forward `request`:
/// the holder's name and the device's status after it, or `None` when no
/// holder answers.
async fn through_holder(
    args: &PortArgs,
    request: Request,
) -> Result<Option<(String, Status)>, Failure> {
    let port = text::printable(&args.port).into_owned();
    let link = |e: control::ControlError| {
        Failure::new(
            Code::Link,
            format!(
                "{e}; the {} may not have reached the device on {port}",
                request.name()
            ),
        )
    };
    let Some(mut c) = control::Connection::open(&args.port).await.map_err(link)? else {
        return Ok(None);
    };
    match c.request(request).await.map_err(link)? {
        Reply::Done { holder, status } => Ok(Some((text::printable(&holder).into_owned(), *status))),
        Reply::Failed {
            holder,
            error,
            link,
        } => Err(Failure::new(
            if link { Code::Link } else { Code::Refused },
            format!(
                "{} holds {port} and sent the {} on its link: {}",
                text::printable(&holder),
                request.name(),
                text::printable(&error)
            ),
        )),
        Reply::Monitoring { .. } => Err(Failure::new(
            Code::Link,
            format!(
                "the helmsman holding {port} answered the {} with a monitor feed; is it the same version?",
                request.name()
            ),
        )),
    }
}

pub fn ports(json: bool) -> Result<Code, Failure> {
    let list = serial::ports()
        .map_err(|e| Failure::new(Code::Link, format!("cannot list serial ports: {e}")))?;
    if json {
        say!("{:#}", serde_json::json!(list));
    } else if list.is_empty() {
        say!("no serial ports found (pseudo-terminals are not listed; pass their path to --port)");
    } else {
        for p in list {
            let mut line = format!("{}  {}", p.path, p.kind);
            if let Some(id) = p.usb_id {
                line.push_str(&format!("  {id}"));
            }
            if let Some(d) = p.details {
                line.push_str(&format!("  {d}"));
            }
            say!("{line}");
        }
    }
    Ok(Code::Ok)
}

fn capabilities(caps: u32) -> Vec<&'static str> {
    [
        (Info::CAP_SIMULATED, "simulated"),
        (Info::CAP_CURRENT_SENSE, "current-sense"),
        (Info::CAP_TELEMETRY, "telemetry"),
        (Info::CAP_START_AT_TICK, "start-at-tick"),
    ]
    .into_iter()
    .filter(|(bit, _)| caps & bit != 0)
    .map(|(_, name)| name)
    .collect()
}

pub async fn info(args: &PortArgs, json: bool) -> Result<Code, Failure> {
    let client = connect_watching(args).await?;
    let i = client.info();
    if json {
        let v = serde_json::json!({
            "port": args.port,
            "protocol_version": i.protocol_version,
            "firmware": i.firmware.as_str(),
            "firmware_version": i.firmware_version.as_str(),
            "limits_mt": { "x": i.limits_mt[0], "y": i.limits_mt[1], "z": i.limits_mt[2] },
            "slew_mt_per_s": { "x": i.slew_mt_per_s[0], "y": i.slew_mt_per_s[1], "z": i.slew_mt_per_s[2] },
            "coil_constant_mt_per_a": {
                "x": i.field_per_current_mt_per_a[0],
                "y": i.field_per_current_mt_per_a[1],
                "z": i.field_per_current_mt_per_a[2],
            },
            "magnitude_limit_mt": i.magnitude_limit_mt,
            "tick_hz": i.tick_hz,
            "program_capacity": i.program_capacity,
            "watchdog_ms": i.watchdog_ms,
            "capabilities": capabilities(i.capabilities),
        });
        say!("{v:#}");
    } else {
        say!("port              {}", args.port);
        say!("firmware          {} {}", i.firmware, i.firmware_version);
        say!("protocol version  {}", i.protocol_version);
        say!(
            "limits            x {} mT, y {} mT, z {} mT",
            i.limits_mt[0],
            i.limits_mt[1],
            i.limits_mt[2]
        );
        say!(
            "slew limits       x {} mT/s, y {} mT/s, z {} mT/s",
            i.slew_mt_per_s[0],
            i.slew_mt_per_s[1],
            i.slew_mt_per_s[2]
        );
        say!(
            "coil constants    x {} mT/A, y {} mT/A, z {} mT/A",
            i.field_per_current_mt_per_a[0],
            i.field_per_current_mt_per_a[1],
            i.field_per_current_mt_per_a[2]
        );
        if let Some(m) = i.magnitude_limit_mt {
            say!("|B| limit         {m} mT");
        }
        say!("tick rate         {} Hz", i.tick_hz);
        say!("program capacity  {} segments", i.program_capacity);
        say!("watchdog          {} ms", i.watchdog_ms);
        say!(
            "capabilities      {}",
            capabilities(i.capabilities).join(", ")
        );
    }
    Ok(Code::Ok)
}

pub async fn status(args: &PortArgs, json: bool) -> Result<Code, Failure> {
    let (s, via) = match through_holder(args, Request::Status).await? {
        Some((holder, s)) => (s, holder),
        None => {
            let client = connect_watching(args).await?;
            let s = client
                .status()
                .await
                .map_err(|e| Failure::client(&args.port, e))?;
            (s, "port".to_owned())
        }
    };
    if json {
        let v = serde_json::json!({
            "via": via,
            "tick": s.tick,
            "state": format!("{:?}", s.state),
            "fault": s.fault.map(|f| explain::fault(&f.fault)),
            "program": s.program,
            "segment": s.segment,
            "setpoint_mt": s.setpoint_mt,
            "current_a": s.current_a,
            "temperature_rise_k": s.temperature_rise_k,
            "further_faults": s.further_faults,
            "tick_backlog": s.tick_backlog,
            "worst_tick_backlog": s.worst_tick_backlog,
            "rx_overflows": s.rx_overflows,
            "rx_errors": s.rx_errors,
        });
        say!("{v:#}");
    } else {
        if via != "port" {
            say!("via       {via}, which holds the port");
        }
        say!("state     {:?}", s.state);
        if let Some(f) = s.fault {
            say!("fault     {} (tick {})", explain::fault(&f.fault), f.tick);
            if s.further_faults > 0 {
                say!(
                    "          and {} more since, not recorded (the first is kept)",
                    s.further_faults
                );
            }
        }
        say!(
            "setpoint  x {:.3} mT, y {:.3} mT, z {:.3} mT",
            s.setpoint_mt[0],
            s.setpoint_mt[1],
            s.setpoint_mt[2]
        );
        say!(
            "current   x {:.3} A, y {:.3} A, z {:.3} A",
            s.current_a[0],
            s.current_a[1],
            s.current_a[2]
        );
        say!(
            "heating   x {:.2} K, y {:.2} K, z {:.2} K above ambient (estimated)",
            s.temperature_rise_k[0],
            s.temperature_rise_k[1],
            s.temperature_rise_k[2]
        );
        say!("tick      {}", s.tick);
        // How late the control ticks ran (now, and at worst since the last
        // status request), and what the receiver lost: what a user checks
        // when a run misbehaves.
        say!(
            "timing    {} ticks behind now, {} at worst since the last status",
            s.tick_backlog,
            s.worst_tick_backlog
        );
        say!(
            "receiver  {} bytes lost to overruns, {} with line errors, since power-on",
            s.rx_overflows,
            s.rx_errors
        );
    }
    Ok(Code::Ok)
}

/// Waits until the device reports idle (or a fault), polling its status.
async fn wait_idle(client: &Client, port: &str, timeout: Duration) -> Result<State, Failure> {
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        let s = client
            .status()
            .await
            .map_err(|e| Failure::client(port, e))?;
        if matches!(s.state, State::Idle | State::Faulted) {
            return Ok(s.state);
        }
        if tokio::time::Instant::now() > deadline {
            return Err(Failure::new(
                Code::Fault,
                format!(
                    "the device is still {:?} after {timeout:?}; check the rig",
                    s.state
                ),
            ));
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Sends a controlled stop and waits for the ramp-down. The stop signal
/// numbered `estop_at` (counting every one so far) turns it into an
/// emergency stop.
async fn ramp_down(
    client: &Client,
    port: &str,
    signals: &Signals,
    estop_at: u32,
) -> Result<State, Failure> {
    client.stop().await.map_err(|e| Failure::client(port, e))?;
    tokio::select! {
        r = wait_idle(client, port, Duration::from_secs(5)) => r,
        s = signals.received(estop_at) => Err(emergency(client, port, s).await),
    }
}

/// An emergency stop on a repeated stop signal, and what to say about it.
async fn emergency(client: &Client, port: &str, first: Stop) -> Failure {
    match client.emergency_stop().await {
        Ok(()) => Failure::new(
            Code::Fault,
            format!(
                "emergency stop on a second {}: output zero, fault latched (`helmsman clear --port {port}` to resume)",
                first.name()
            ),
        ),
        Err(e) => Failure::client(port, e),
    }
}

/// A link failure while the rig holds a field: what happened, and that the
/// device's watchdog ramps it down, since this host can no longer.
fn lost_while_holding(port: &str, why: LinkError) -> Failure {
    let silent = matches!(why, LinkError::Silent(_));
    let mut f = Failure::client(port, why.into());
    if !silent {
        f.message.push_str(
            "; the fields could not be ramped down from here: the device's watchdog does it on its own",
        );
    }
    f
}

/// What ended a hold.
#[derive(Clone, Copy)]
enum HoldEnd {
    /// `--for` elapsed.
    Elapsed,
    /// A stop signal.
    Signal(Stop),
    /// `helmsman stop` from another terminal.
    Remote,
    /// `helmsman estop` from another terminal: the device is faulted.
    Estop,
}

/// Holds constant fields until a stop signal, a stop from another terminal
/// or the end of `hold`, then ramps them down. A refused field changes
/// nothing on the device. Telemetry (10 Hz) feeds the monitors.
pub async fn set(
    args: &PortArgs,
    mt: [Option<f32>; 3],
    hold: Option<Duration>,
    json: bool,
) -> Result<Code, Failure> {
    if mt.iter().all(Option::is_none) {
        return Err(Failure::new(
            Code::Usage,
            "give at least one of --x, --y, --z (in mT)",
        ));
    }
    let fields = mt.map(|v| v.unwrap_or(0.0));
    let signals = Signals::install()?;
    let client = Arc::new(connect(args).await?);
    if let Some(s) = signals.first() {
        return Err(Failure::new(
            s.code(),
            format!(
                "stopped by {} before the field was set; nothing changed",
                s.name()
            ),
        ));
    }
    let server = listen(args, &client, "set");
    let mut events = client.events();
    client
        .set_fields(fields)
        .await
        .map_err(|e| Failure::client(&args.port, e))?;
    let held_since = std::time::Instant::now();
    let tick_hz = f64::from(client.info().tick_hz.max(1));
    // Only for the monitors: a hold works without it.
    let subscribed = server.is_some()
        && client.info().capabilities & Info::CAP_TELEMETRY != 0
        && client.subscribe(10).await.is_ok();
    note!(
        "holding x {} mT, y {} mT, z {} mT; {}",
        fields[0],
        fields[1],
        fields[2],
        match hold {
            Some(d) => format!("for {:.3} s, then ramping down", d.as_secs_f64()),
            None => "press Ctrl-C to ramp down".into(),
        }
    );
    let elapsed = async {
        match hold {
            Some(d) => tokio::time::sleep(d).await,
            None => std::future::pending().await,
        }
    };
    tokio::pin!(elapsed);
    let mut first_tick = None;
    let end = loop {
        tokio::select! {
            s = signals.received(1) => break HoldEnd::Signal(s),
            () = &mut elapsed => break HoldEnd::Elapsed,
            () = remote_stop(server.as_ref()) => break HoldEnd::Remote,
            () = remote_estop(server.as_ref()) => break HoldEnd::Estop,
            why = client.closed() => return Err(lost_while_holding(&args.port, why)),
            ev = events.recv() => {
                if let (Ok(Event::Telemetry { sample, .. }), Some(server)) = (ev, &server) {
                    let t0 = *first_tick.get_or_insert(sample.tick);
                    server.publish(monitor_sample(&sample, (sample.tick as f64 - t0 as f64) / tick_hz, None, None));
                }
            }
        }
    };
    if let HoldEnd::Estop = end {
        if subscribed {
            let _ = client.subscribe(0).await;
        }
        if let Some(s) = server {
            s.close("an emergency stop from another terminal ended the hold")
                .await;
        }
        return Err(Failure::new(
            Code::Fault,
            format!(
                "emergency stop from another terminal (`helmsman estop`): output zero, fault latched \
                 (`helmsman clear --port {}` to resume)",
                text::printable(&args.port)
            ),
        ));
    }
    match end {
        HoldEnd::Signal(s) => note!("{}: ramping down (again for an emergency stop)", s.name()),
        HoldEnd::Remote => note!("stop from another terminal: ramping down"),
        HoldEnd::Elapsed | HoldEnd::Estop => {}
    }
    // After a signal, the next one is the second; otherwise the first one
    // during the ramp-down only asks for what is already happening.
    let estop_at = if matches!(end, HoldEnd::Signal(_)) {
        2
    } else {
        signals.count() + 2
    };
    let held = held_since.elapsed();
    let ramped = ramp_down(&client, &args.port, &signals, estop_at).await;
    if subscribed {
        // Best effort: the subscription would outlive this command.
        let _ = client.subscribe(0).await;
    }
    if let Some(s) = server {
        s.close(match &ramped {
            Ok(_) => "the hold ended: fields ramped down",
            Err(_) => "the hold ended without a ramp-down",
        })
        .await;
    }
    let state = ramped?;
    note!("ramped down");
    if json {
        let stopped_by = match end {
            HoldEnd::Signal(s) => Some(s.name()),
            HoldEnd::Remote => Some("helmsman stop"),
            HoldEnd::Elapsed | HoldEnd::Estop => None,
        };
        let v = serde_json::json!({
            "port": args.port,
            "fields_mt": { "x": fields[0], "y": fields[1], "z": fields[2] },
            "held_s": held.as_secs_f64(),
            "stopped_by": stopped_by,
            "ramped_down": true,
            "state": format!("{state:?}"),
        });
        say!("{v:#}");
    }
    match end {
        HoldEnd::Elapsed | HoldEnd::Estop => Ok(Code::Ok),
        // Ctrl-C, or a stop from another terminal, is how an open-ended
        // hold is meant to end.
        HoldEnd::Signal(Stop::Interrupt) | HoldEnd::Remote if hold.is_none() => Ok(Code::Ok),
        HoldEnd::Remote => Err(Failure::new(
            Code::Stopped,
            "stopped from another terminal (`helmsman stop`): the fields were ramped down",
        )),
        HoldEnd::Signal(s) => Err(Failure::new(
            s.code(),
            format!("stopped by {}: the fields were ramped down", s.name()),
        )),
    }
}

/// A telemetry sample as the monitors see it.
fn monitor_sample(
    t: &helmsman_protocol::Telemetry,
    t_s: f64,
    label: Option<String>,
    progress: Option<f64>,
) -> MonitorSample {
    MonitorSample {
        t_s,
        tick: t.tick,
        state: t.state,
        segment: t.segment,
        label,
        progress,
        setpoint_mt: t.setpoint_mt,
        current_a: t.current_a,
        fault: None,
        dropped: 0,
    }
}

/// The one-shot commands.
pub enum Simple {
    Stop,
    EmergencyStop,
    ClearFault,
}

/// Sends a one-shot command: a stop or an emergency stop through the
/// helmsman holding the port when one does, otherwise (and `clear`
/// always) on the port itself.
pub async fn simple(args: &PortArgs, what: Simple, json: bool) -> Result<Code, Failure> {
    let request = match what {
        Simple::Stop => Some(Request::Stop),
        Simple::EmergencyStop => Some(Request::Estop),
        Simple::ClearFault => None,
    };
    if let Some(request) = request {
        if let Some((holder, s)) = through_holder(args, request).await? {
            let text = match what {
                Simple::Stop if !matches!(s.state, State::Idle | State::Faulted) => {
                    return Err(Failure::new(
                        Code::Fault,
                        format!(
                            "{holder} sent the stop, but the device is still {:?}; check the rig",
                            s.state
                        ),
                    ))
                }
                Simple::Stop => format!("stopped: {:?}", s.state),
                _ => "emergency stop: output zero, fault latched (`helmsman clear` to resume once the holder ends)".to_owned(),
            };
            if json {
                let v = serde_json::json!({
                    "port": args.port,
                    "command": request.name(),
                    "state": format!("{:?}", s.state),
                    "fault": s.fault.map(|f| explain::fault(&f.fault)),
                    "via": holder,
                });
                say!("{v:#}");
            } else {
                say!("{text} (through {holder}, which holds the port)");
            }
            return Ok(Code::Ok);
        }
    }
    let err = |e| Failure::client(&args.port, e);
    let (client, command, text) = match what {
        Simple::Stop => {
            let client = connect(args).await?;
            client.stop().await.map_err(err)?;
            let state = wait_idle(&client, &args.port, Duration::from_secs(5)).await?;
            (client, "stop", format!("stopped: {state:?}"))
        }
        Simple::EmergencyStop => match emergency_stop_first(args).await? {
            Stopped::ThisVersion(client) => (
                client,
                "estop",
                "emergency stop: output zero, fault latched (`helmsman clear` to resume)".into(),
            ),
            // A device of another version: stopped, and nothing more to
            // ask it in a language it speaks.
            Stopped::OtherVersion(version) => {
                if json {
                    let v = serde_json::json!({
                        "port": args.port,
                        "command": "estop",
                        "device_protocol_version": version,
                        "via": "port",
                    });
                    say!("{v:#}");
                } else {
                    say!(
                        "emergency stop: output zero, fault latched (the device speaks protocol \
                         version {version}, this helmsman {}: clear it with tools of its version)",
                        helmsman_protocol::PROTOCOL_VERSION
                    );
                }
                return Ok(Code::Ok);
            }
        },
        Simple::ClearFault => {
            let client = connect(args).await?;
            client.clear_fault().await.map_err(err)?;
            (client, "clear", "fault cleared: idle".into())
        }
    };
    if json {
        // The device's own word on where it is now.
        let s = client.status().await.map_err(err)?;
        let v = serde_json::json!({
            "port": args.port,
            "command": command,
            "state": format!("{:?}", s.state),
            "fault": s.fault.map(|f| explain::fault(&f.fault)),
            "via": "port",
        });
        say!("{v:#}");
    } else {
        say!("{text}");
    }
    Ok(Code::Ok)
}

/// Where a run's results go.
pub struct RunOutputs<'a> {
    /// The script's path as given, for the recording's header.
    pub script: &'a str,
    /// The telemetry recording (CSV), written as the samples arrive.
    pub record: Option<&'a Path>,
    /// Whether an existing recording may be replaced.
    pub force: bool,
    /// The plot of the recorded setpoints (.svg or .png).
    pub plot: Option<&'a Path>,
    /// The telemetry rate asked of the device, Hz.
    pub telemetry_hz: u16,
    /// Whether the summary is JSON.
    pub json: bool,
    /// Where the JSON summary goes instead of standard output (a command
    /// that prints it inside its own).
    pub summary: Option<&'a mut serde_json::Value>,
}

struct Bar<'a> {
    bar: ProgressBar,
    program: &'a Program,
    recorder: Recorder,
    /// The control socket's monitors get every sample too.
    server: Option<&'a Server>,
}

impl Progress for Bar<'_> {
    fn sample(&mut self, s: &Sample, fraction: f64) {
        self.recorder.push(s);
        if let Some(server) = self.server {
            let label = s
                .telemetry
                .segment
                .and_then(|i| self.program.sources.get(i as usize))
                .and_then(|src| src.label.clone());
            server.publish(monitor_sample(&s.telemetry, s.t_s, label, Some(fraction)));
        }
        self.bar
            .set_position((fraction * self.bar.length().unwrap_or(1) as f64) as u64);
        let label = s
            .telemetry
            .segment
            .and_then(|i| self.program.sources.get(i as usize))
            .and_then(|src| src.label.clone())
            .unwrap_or_default();
        let b = s.telemetry.setpoint_mt;
        self.bar.set_message(format!(
            "{:?} {label}  B = ({:6.2}, {:6.2}, {:6.2}) mT",
            s.telemetry.state, b[0], b[1], b[2]
        ));
    }

    fn stopping(&mut self) {
        self.bar
            .set_message("stopping: ramping down (Ctrl-C again for an emergency stop)");
    }
}

/// Runs `program` on the device at `args` and writes the outputs; shared by
/// `run` and `demo`.
///
/// The output names are checked before the port is opened. Whatever ends
/// the run (its end, a fault, a stop signal, a failing recording, a lost
/// link), the recording and the plot hold every sample that arrived, and
/// the last line says how it ended and whether the fields were ramped down.
pub async fn run(args: &PortArgs, program: &Program, out: RunOutputs<'_>) -> Result<Code, Failure> {
    if let Some(p) = out.record {
        let existing = if out.force {
            Existing::Replace
        } else {
            Existing::Keep
        };
        output::check_writable(p, "--record", existing)?;
        output::check_not_input(p, "--record", &[Path::new(out.script)])?;
    }
    if let Some(p) = out.plot {
        output::check_plot(p, "--plot")?;
        output::check_not_input(p, "--plot", &[Path::new(out.script)])?;
        if out.record == Some(p) {
            return Err(Failure::new(
                Code::Usage,
                "--record and --plot name the same file; give them different names",
            ));
        }
    }
    let signals = Signals::install()?;
    let client = Arc::new(connect(args).await?);
    if let Some(s) = signals.first() {
        return Err(Failure::new(
            s.code(),
            format!(
                "stopped by {} before the run started; nothing changed",
                s.name()
            ),
        ));
    }
    let server = listen(args, &client, "run");
    let estop = {
        let client = client.clone();
        let signals = signals.clone();
        tokio::spawn(async move {
            signals.received(2).await;
            let _ = client.emergency_stop().await;
        })
    };
    let bar = ProgressBar::new((program.duration_s() * 1000.0).round() as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{bar:30}] {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let header = run::RecordingHeader::new(out.script, program, client.info());
    // The field of the currents only where they are measured: from the
    // setpoint's currents it would be the setpoint again, drawn as if it
    // were a measurement.
    let sensed = client.info().capabilities & Info::CAP_CURRENT_SENSE != 0;
    let recorder = Recorder::new(
        out.record,
        Some(header),
        sensed.then_some(client.info().field_per_current_mt_per_a),
    );
    let record_failed = recorder.failed();
    let mut progress = Bar {
        bar,
        program,
        recorder,
        server: server.as_ref(),
    };
    let options = RunOptions {
        telemetry_hz: out.telemetry_hz,
        // The recorder takes every sample as it comes.
        keep_samples: false,
        ..RunOptions::default()
    };
    let stop = {
        let signals = signals.clone();
        let server = server.as_ref();
        async move {
            tokio::select! {
                _ = signals.received(1) => {}
                () = record_failed.notified() => {}
                () = remote_stop(server) => {}
            }
        }
    };
    let result = run::run_program(&client, program, &options, &mut progress, stop).await;
    progress.bar.finish_and_clear();
    estop.abort();
    let estopped = signals.count() >= 2;
    let asked = server.as_ref().map(Server::asked).unwrap_or_default();
    let mut recorder = progress.recorder;
    let samples = recorder.count;
    if samples == 0 {
        // Refused or failed before the device sent anything: nothing was
        // created, and the error says why.
        if let Err(e) = &result {
            let failure = if asked.estop {
                Failure::new(
                    Code::Fault,
                    format!(
                        "emergency stop from another terminal (`helmsman estop`) before the program started: \
                         output zero, fault latched (`helmsman clear --port {}` to resume)",
                        text::printable(&args.port)
                    ),
                )
            } else {
                run_failure(&args.port, e, estopped)
            };
            if let Some(s) = server {
                // An estop from another terminal may be what refused the
                // upload: its answer is let out before the process ends.
                s.close(&format!("the run failed: {}", failure.message))
                    .await;
            }
            return Err(failure);
        }
    }

    // The outputs first, from whatever arrived, so that no ending costs them.
    let mut secondary: Vec<Failure> = Vec::new();
    let recorded = recorder.finish();
    let record_error = match (&recorded, recorder.path()) {
        (Ok(true), Some(p)) => {
            note!("telemetry: {} ({samples} samples)", printable_path(p));
            None
        }
        (Ok(_), Some(_)) => {
            note!("telemetry: nothing recorded, no sample arrived");
            None
        }
        (Ok(_), None) => None,
        (Err(e), path) => {
            let path = path.map(printable_path).unwrap_or_default();
            // Only a plot keeps the samples beyond the summary's count.
            let kept = if out.plot.is_some() {
                format!("its {samples} samples are in the plot and the summary")
            } else {
                format!(
                    "its {samples} samples are counted in the summary, and no --plot keeps them"
                )
            };
            Some(Failure::new(
                Code::Usage,
                format!(
                    "cannot write the telemetry to {path}: {e}; {kept}; {} and rerun to keep a recording",
                    output::advice(e)
                ),
            ))
        }
    };
    if let Some(path) = out.plot {
        let marks = plot::boundaries(program);
        match plot::fields_with(
            path,
            &if sensed {
                format!(
                    "{}: recorded field setpoints, the field of the measured currents and the currents",
                    program.name
                )
            } else {
                format!(
                    "{}: recorded field setpoints and commanded currents",
                    program.name
                )
            },
            &recorder.setpoints,
            client.info().limits_mt,
            &plot::Extras {
                boundaries: &marks,
                currents: Some(&recorder.currents),
                currents_commanded: !sensed,
                measured: recorder.field_of_currents.as_ref(),
                own_scales: false,
            },
        ) {
            Ok(()) => note!("plot: {}", printable_path(path)),
            Err(plot::PlotError::Empty) => note!("plot: nothing to plot, no sample arrived"),
            Err(e) => secondary.push(Failure::new(
                Code::Usage,
                text::printable(&e.to_string()).into_owned(),
            )),
        }
    }

    let (ending, failure) = match &result {
        Ok(report) => match &report.outcome {
            Outcome::Completed => ("completed".to_owned(), None),
            Outcome::Stopped => match signals.first() {
                Some(s) => (
                    format!("stopped by {}; fields ramped down", s.name()),
                    Some(Failure::new(
                        s.code(),
                        format!(
                            "stopped by {}: the run was stopped and the fields ramped down",
                            s.name()
                        ),
                    )),
                ),
                None if asked.stop => (
                    "stopped from another terminal (`helmsman stop`); fields ramped down"
                        .to_owned(),
                    Some(Failure::new(
                        Code::Stopped,
                        "stopped from another terminal (`helmsman stop`): the run was stopped and the fields ramped down",
                    )),
                ),
                None => (
                    "stopped because the recording failed; fields ramped down".to_owned(),
                    None,
                ),
            },
            Outcome::Faulted(f)
                if asked.estop && f.fault == helmsman_protocol::Fault::EmergencyStop =>
            {
                let what = format!(
                    "emergency stop from another terminal (`helmsman estop`): output zero, fault latched \
                     (`helmsman clear --port {}` to resume)",
                    text::printable(&args.port)
                );
                (what.clone(), Some(Failure::new(Code::Fault, what)))
            }
            Outcome::Faulted(f) => {
                let what = format!(
                    "fault: {} (output is zero; `helmsman clear` to resume)",
                    explain::fault(&f.fault)
                );
                (what.clone(), Some(Failure::new(Code::Fault, what)))
            }
        },
        Err(e) => {
            let f = run_failure(&args.port, e, estopped);
            (f.message.clone(), Some(f))
        }
    };
    if let Some(s) = server {
        s.close(&format!("the run ended: {ending}")).await;
    }
    let lost = result.as_ref().ok().map(|r| r.lost_samples);
    if out.json {
        let v = serde_json::json!({
            "outcome": ending,
            "samples": samples,
            "lost_samples": lost,
            "start_tick": result.as_ref().ok().map(|r| r.start_tick),
            "duration_s": program.duration_s(),
        });
        match out.summary {
            Some(into) => *into = v,
            None => say!("{v:#}"),
        }
    } else {
        let lost = lost.map_or_else(|| "lost unknown".to_owned(), |l| format!("{l} lost"));
        // After the ending, which may hold a parenthesis of its own.
        say!("{}: {ending}; {samples} samples, {lost}", program.name);
    }
    // The run's own ending decides the exit code; a failing output is said
    // too, and decides it when the run itself went well.
    let mut failures = failure.into_iter().chain(record_error).chain(secondary);
    match failures.next() {
        None => Ok(Code::Ok),
        Some(first) => {
            for other in failures {
                note!("error: {}", other.message);
            }
            Err(first)
        }
    }
}

/// A file name made safe to print.
fn printable_path(p: &Path) -> String {
    text::printable(&p.display().to_string()).into_owned()
}

/// What to say about a run that ended in an error.
fn run_failure(port: &str, e: &run::RunError, estopped: bool) -> Failure {
    if estopped {
        return Failure::new(
            Code::Fault,
            format!("emergency stop on a second signal: output zero, fault latched (`helmsman clear --port {port}` to resume)"),
        );
    }
    match e {
        run::RunError::Client(helmsman_host::client::Error::Link(why)) => {
            lost_while_holding(port, why.clone())
        }
        run::RunError::Client(e) => Failure::client(port, e.clone()),
        other => Failure::new(Code::Fault, other.to_string()),
    }
}
