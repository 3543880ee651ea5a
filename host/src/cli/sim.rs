//! `demo`: a demonstration of the study on the simulated rig, through the
//! same serial path as `run`.

use std::path::PathBuf;
use std::time::Duration;

use helmsman_host::demo::{self, Simulator, DEMOS};
use helmsman_host::gait;

use super::device::{self, RunOutputs};
use super::{Code, Failure, PortArgs};

pub fn list() {
    for d in DEMOS {
        say!("{:<10} {}", d.name, d.title);
    }
}

pub async fn demo(name: &str, out: Option<PathBuf>) -> Result<Code, Failure> {
    let Some(d) = demo::find(name) else {
        let names: Vec<&str> = DEMOS.iter().map(|d| d.name).collect();
        return Err(Failure::new(
            Code::Usage,
            format!(
                "no demonstration \"{name}\"; choose one of: {}",
                names.join(", ")
            ),
        ));
    };
    let program = gait::parse_str(d.script, &format!("examples/{}.toml", d.name))
        .map_err(|e| Failure::new(Code::Usage, e.to_string()))?;
    let dir = out.unwrap_or_else(|| PathBuf::from(format!("out/demo-{}", d.name)));
    std::fs::create_dir_all(&dir)
        .map_err(|e| Failure::new(Code::Usage, format!("cannot create {}: {e}", dir.display())))?;
    let exe = demo::find_simulator()
        .ok_or_else(|| Failure::new(Code::Simulator, demo::SimError::NotFound.to_string()))?;
    let sim = Simulator::start(&exe, d.name, &dir)
        .await
        .map_err(|e| Failure::new(Code::Simulator, e.to_string()))?;
    note!("{}: {} (simulated rig on {})", d.name, d.title, sim.port());
    let args = PortArgs {
        port: sim.port().to_owned(),
        baud: helmsman_host::serial::DEFAULT_BAUD,
        timeout_ms: 300,
    };
    let telemetry = dir.join("telemetry.csv");
    let fields = dir.join("fields.png");
    let ran = device::run(
        &args,
        &program,
        RunOutputs {
            record: Some(&telemetry),
            // A demonstration's directory holds its last results.
            force: true,
            plot: Some(&fields),
            telemetry_hz: 100,
            json: false,
        },
    )
    .await;
    // Whatever happened, let the simulator write its trajectory.
    let finished = sim.finish(Duration::from_secs(60)).await;
    let code = ran?;
    let output = finished.map_err(|e| Failure::new(Code::Simulator, e.to_string()))?;
    for line in output {
        note!("hil-sim: {line}");
    }
    say!("telemetry:  {}", telemetry.display());
    say!("fields:     {}", fields.display());
    for f in ["trajectory.csv", "trajectory.png"] {
        let p = dir.join(f);
        if p.exists() {
            say!(
                "{:<11} {}",
                format!("{}:", f.trim_end_matches(".csv").trim_end_matches(".png")),
                p.display()
            );
        }
    }
    Ok(code)
}
