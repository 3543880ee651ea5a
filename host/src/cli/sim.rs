//! `demo`: a demonstration of the study on the simulated rig, through the
//! same serial path as `run`.

use std::path::PathBuf;
use std::time::Duration;

use helmsman_host::demo::{self, Simulator, DEMOS};
use helmsman_host::gait;

use super::device::{self, RunOutputs};
use super::{Code, Failure, PortArgs};

pub fn list(json: bool) {
    if json {
        let v: Vec<_> = DEMOS
            .iter()
            .map(|d| serde_json::json!({ "name": d.name, "title": d.title }))
            .collect();
        say!("{:#}", serde_json::Value::from(v));
        return;
    }
    for d in DEMOS {
        say!("{:<10} {}", d.name, d.title);
    }
}

pub async fn demo(name: &str, out: Option<PathBuf>, json: bool) -> Result<Code, Failure> {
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
    let mut summary = serde_json::Value::Null;
    let telemetry = dir.join("telemetry.csv");
    let fields = dir.join("fields.png");
    let ran = device::run(
        &args,
        &program,
        RunOutputs {
            script: &format!("examples/{}.toml", d.name),
            record: Some(&telemetry),
            // A demonstration's directory holds its last results.
            force: true,
            plot: Some(&fields),
            telemetry_hz: 100,
            json,
            summary: Some(&mut summary),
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
    let trajectory: Vec<PathBuf> = ["trajectory.csv", "trajectory.png"]
        .iter()
        .map(|f| dir.join(f))
        .filter(|p| p.exists())
        .collect();
    if json {
        let v = serde_json::json!({
            "demo": d.name,
            "run": summary,
            "telemetry": telemetry.display().to_string(),
            "fields": fields.display().to_string(),
            "trajectory": trajectory.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        });
        say!("{v:#}");
        return Ok(code);
    }
    say!("telemetry:  {}", telemetry.display());
    say!("fields:     {}", fields.display());
    for p in trajectory {
        let f = p.file_name().and_then(|f| f.to_str()).unwrap_or_default();
        say!(
            "{:<11} {}",
            format!("{}:", f.trim_end_matches(".csv").trim_end_matches(".png")),
            p.display()
        );
    }
    Ok(code)
}
