//! Commands that talk to a device: `ports`, `info`, `status`, `run`, `set`,
//! `stop`, `estop`, `clear`.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use helmsman_host::client::{Client, Options};
use helmsman_host::gait::Program;
use helmsman_host::run::{self, Outcome, Progress, RunOptions, Sample};
use helmsman_host::{explain, plot, serial};
use helmsman_protocol::{Info, State};
use indicatif::{ProgressBar, ProgressStyle};
use tokio::sync::watch;

use super::{Code, Failure, PortArgs};

/// Opens the port and the session.
pub async fn connect(args: &PortArgs) -> Result<Client, Failure> {
    let stream = serial::open(&args.port, args.baud).map_err(Failure::open)?;
    let options = Options {
        timeout: Duration::from_millis(args.timeout_ms.max(1)),
        ..Options::default()
    };
    Client::connect(stream, options)
        .await
        .map_err(|e| Failure::client(&args.port, e))
}

pub fn ports(json: bool) -> Result<Code, Failure> {
    let list = serial::ports()
        .map_err(|e| Failure::new(Code::Link, format!("cannot list serial ports: {e}")))?;
    if json {
        println!("{:#}", serde_json::json!(list));
    } else if list.is_empty() {
        println!(
            "no serial ports found (pseudo-terminals are not listed; pass their path to --port)"
        );
    } else {
        for p in list {
            let mut line = format!("{}  {}", p.path, p.kind);
            if let Some(id) = p.usb_id {
                line.push_str(&format!("  {id}"));
            }
            if let Some(d) = p.details {
                line.push_str(&format!("  {d}"));
            }
            println!("{line}");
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
    let client = connect(args).await?;
    let i = client.info();
    if json {
        let v = serde_json::json!({
            "port": args.port,
            "protocol_version": i.protocol_version,
            "firmware": i.firmware.as_str(),
            "firmware_version": i.firmware_version.as_str(),
            "limits_mt": { "x": i.limits_mt[0], "y": i.limits_mt[1], "z": i.limits_mt[2] },
            "slew_mt_per_s": { "x": i.slew_mt_per_s[0], "y": i.slew_mt_per_s[1], "z": i.slew_mt_per_s[2] },
            "magnitude_limit_mt": i.magnitude_limit_mt,
            "tick_hz": i.tick_hz,
            "program_capacity": i.program_capacity,
            "watchdog_ms": i.watchdog_ms,
            "capabilities": capabilities(i.capabilities),
        });
        println!("{v:#}");
    } else {
        println!("port              {}", args.port);
        println!("firmware          {} {}", i.firmware, i.firmware_version);
        println!("protocol version  {}", i.protocol_version);
        println!(
            "limits            x {} mT, y {} mT, z {} mT",
            i.limits_mt[0], i.limits_mt[1], i.limits_mt[2]
        );
        println!(
            "slew limits       x {} mT/s, y {} mT/s, z {} mT/s",
            i.slew_mt_per_s[0], i.slew_mt_per_s[1], i.slew_mt_per_s[2]
        );
        if let Some(m) = i.magnitude_limit_mt {
            println!("|B| limit         {m} mT");
        }
        println!("tick rate         {} Hz", i.tick_hz);
        println!("program capacity  {} segments", i.program_capacity);
        println!("watchdog          {} ms", i.watchdog_ms);
        println!(
            "capabilities      {}",
            capabilities(i.capabilities).join(", ")
        );
    }
    Ok(Code::Ok)
}

pub async fn status(args: &PortArgs, json: bool) -> Result<Code, Failure> {
    let client = connect(args).await?;
    let s = client
        .status()
        .await
        .map_err(|e| Failure::client(&args.port, e))?;
    if json {
        let v = serde_json::json!({
            "tick": s.tick,
            "state": format!("{:?}", s.state),
            "fault": s.fault.map(|f| explain::fault(&f.fault)),
            "program": s.program,
            "segment": s.segment,
            "setpoint_mt": s.setpoint_mt,
            "current_a": s.current_a,
            "temperature_rise_k": s.temperature_rise_k,
        });
        println!("{v:#}");
    } else {
        println!("state     {:?}", s.state);
        if let Some(f) = s.fault {
            println!("fault     {} (tick {})", explain::fault(&f.fault), f.tick);
        }
        println!(
            "setpoint  x {:.3} mT, y {:.3} mT, z {:.3} mT",
            s.setpoint_mt[0], s.setpoint_mt[1], s.setpoint_mt[2]
        );
        println!("tick      {}", s.tick);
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

/// A Ctrl-C counter: the first press asks for a controlled stop, the second
/// for an emergency stop.
fn interrupts() -> watch::Receiver<u32> {
    let (tx, rx) = watch::channel(0u32);
    tokio::spawn(async move {
        let mut n = 0;
        while tokio::signal::ctrl_c().await.is_ok() {
            n += 1;
            if tx.send(n).is_err() {
                return;
            }
        }
    });
    rx
}

async fn pressed(mut rx: watch::Receiver<u32>, times: u32) {
    while *rx.borrow_and_update() < times {
        if rx.changed().await.is_err() {
            std::future::pending::<()>().await;
        }
    }
}

pub async fn set(
    args: &PortArgs,
    mt: [Option<f32>; 3],
    hold: Option<Duration>,
) -> Result<Code, Failure> {
    if mt.iter().all(Option::is_none) {
        return Err(Failure::new(
            Code::Usage,
            "give at least one of --x, --y, --z (in mT)",
        ));
    }
    let fields = mt.map(|v| v.unwrap_or(0.0));
    let client = connect(args).await?;
    client
        .set_fields(fields)
        .await
        .map_err(|e| Failure::client(&args.port, e))?;
    eprintln!(
        "holding x {} mT, y {} mT, z {} mT; {}",
        fields[0],
        fields[1],
        fields[2],
        match hold {
            Some(d) => format!("for {:.3} s, then ramping down", d.as_secs_f64()),
            None => "press Ctrl-C to ramp down".into(),
        }
    );
    let ctrl_c = interrupts();
    let link = tokio::select! {
        () = pressed(ctrl_c, 1) => None,
        () = async { match hold { Some(d) => tokio::time::sleep(d).await, None => std::future::pending().await } } => None,
        why = client.closed() => Some(why),
    };
    if let Some(why) = link {
        return Err(Failure::client(&args.port, why.into()));
    }
    client
        .stop()
        .await
        .map_err(|e| Failure::client(&args.port, e))?;
    wait_idle(&client, &args.port, Duration::from_secs(5)).await?;
    eprintln!("ramped down");
    Ok(Code::Ok)
}

/// The one-shot commands.
pub enum Simple {
    Stop,
    EmergencyStop,
    ClearFault,
}

pub async fn simple(args: &PortArgs, what: Simple) -> Result<Code, Failure> {
    let client = connect(args).await?;
    let err = |e| Failure::client(&args.port, e);
    match what {
        Simple::Stop => {
            client.stop().await.map_err(err)?;
            let state = wait_idle(&client, &args.port, Duration::from_secs(5)).await?;
            println!("stopped: {state:?}");
        }
        Simple::EmergencyStop => {
            client.emergency_stop().await.map_err(err)?;
            println!("emergency stop: output zero, fault latched (`helmsman clear` to resume)");
        }
        Simple::ClearFault => {
            client.clear_fault().await.map_err(err)?;
            println!("fault cleared: idle");
        }
    }
    Ok(Code::Ok)
}

/// Where a run's results go.
pub struct RunOutputs<'a> {
    pub record: Option<&'a Path>,
    pub plot: Option<&'a Path>,
    pub telemetry_hz: u16,
    pub json: bool,
}

struct Bar<'a> {
    bar: ProgressBar,
    program: &'a Program,
}

impl Progress for Bar<'_> {
    fn sample(&mut self, s: &Sample, fraction: f64) {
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
pub async fn run(args: &PortArgs, program: &Program, out: RunOutputs<'_>) -> Result<Code, Failure> {
    let client = Arc::new(connect(args).await?);
    let ctrl_c = interrupts();
    let estop = {
        let client = client.clone();
        let rx = ctrl_c.clone();
        tokio::spawn(async move {
            pressed(rx, 2).await;
            let _ = client.emergency_stop().await;
        })
    };
    let bar = ProgressBar::new((program.duration_s() * 1000.0).round() as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{bar:30}] {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let mut progress = Bar { bar, program };
    let options = RunOptions {
        telemetry_hz: out.telemetry_hz,
        ..RunOptions::default()
    };
    let result = run::run_program(
        &client,
        program,
        &options,
        &mut progress,
        pressed(ctrl_c, 1),
    )
    .await;
    progress.bar.finish_and_clear();
    estop.abort();
    let report = result.map_err(|e| match e {
        run::RunError::Client(e) => Failure::client(&args.port, e),
        other => Failure::new(Code::Fault, other.to_string()),
    })?;
    // A recording that cannot be written (a full disk) must not cost the
    // rest: the plot and the summary are still made from the samples in
    // memory, and the failure is reported after them.
    let mut record_failed = None;
    if let Some(path) = out.record {
        match run::write_telemetry_csv(path, &report.samples) {
            Ok(()) => eprintln!("telemetry: {}", path.display()),
            Err(e) => {
                record_failed = Some(Failure::new(
                    Code::Usage,
                    format!(
                        "cannot write the telemetry to {}: {e}; the run itself finished and \
                         its {} samples are in the plot and summary; free space and rerun to \
                         keep a recording",
                        path.display(),
                        report.samples.len()
                    ),
                ))
            }
        }
    }
    if let Some(path) = out.plot {
        let points: Vec<plot::Point> = report
            .samples
            .iter()
            .map(|s| (s.t_s, s.telemetry.setpoint_mt))
            .collect();
        plot::fields(
            path,
            &format!("{}: recorded field setpoints", program.name),
            &points,
            client.info().limits_mt,
        )
        .map_err(|e| Failure::new(Code::Usage, e.to_string()))?;
        eprintln!("plot: {}", path.display());
    }
    let (code, outcome) = match &report.outcome {
        Outcome::Completed => (Code::Ok, "completed".to_owned()),
        Outcome::Stopped => (Code::Interrupted, "stopped; fields ramped down".to_owned()),
        Outcome::Faulted(f) => (
            Code::Fault,
            format!(
                "fault: {} (output is zero; `helmsman clear` to resume)",
                explain::fault(&f.fault)
            ),
        ),
    };
    if out.json {
        let v = serde_json::json!({
            "outcome": outcome,
            "samples": report.samples.len(),
            "lost_samples": report.lost_samples,
            "start_tick": report.start_tick,
            "duration_s": program.duration_s(),
        });
        println!("{v:#}");
    } else {
        println!(
            "{}: {outcome} ({} samples, {} lost)",
            program.name,
            report.samples.len(),
            report.lost_samples
        );
    }
    if let Some(f) = record_failed {
        return Err(f);
    }
    match code {
        Code::Ok => Ok(code),
        Code::Interrupted => Err(Failure::new(
            code,
            "interrupted: the run was stopped and the fields ramped down",
        )),
        _ => Err(Failure::new(code, outcome)),
    }
}
