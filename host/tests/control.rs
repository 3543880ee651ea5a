//! The control socket against a device core in memory: a monitor that
//! reads too slowly loses samples, counted, while the holder never waits
//! for it; requests that are not the control protocol are answered with
//! what is wrong; a stop and an emergency stop are forwarded to the device.

mod support;

use std::sync::Arc;

use helmsman_host::client::{Client, Options};
use helmsman_host::control::{Connection, Feed, MonitorSample, Reply, Request, Server};
use helmsman_protocol::State;
use support::{memory_device, Knobs};
use tokio::io::{AsyncBufReadExt, AsyncWriteExt, BufReader};

/// A port name of this test alone: its socket is its own.
fn port(name: &str) -> String {
    format!("control-test-{name}-{}", std::process::id())
}

async fn holder(name: &str) -> (Server, String) {
    let client = Client::connect(memory_device(Knobs::default()), Options::default())
        .await
        .expect("connect");
    let port = port(name);
    let server = Server::bind(&port, Arc::new(client), "test holder".into()).expect("bind");
    (server, port)
}

fn sample(tick: u64) -> MonitorSample {
    MonitorSample {
        t_s: tick as f64 / 1000.0,
        tick,
        state: State::Running,
        segment: Some(0),
        label: None,
        progress: Some(0.5),
        setpoint_mt: [0.0, 5.0, 0.0],
        current_a: [0.0, 1.0, 0.0],
        fault: None,
        dropped: 0,
    }
}

#[tokio::test]
async fn a_slow_monitor_loses_samples_counted_and_never_holds_up_the_holder() {
    let (server, port) = holder("slow").await;
    let mut conn = Connection::open(&port).await.unwrap().expect("a holder");
    let reply = conn.request(Request::Monitor).await.unwrap();
    assert!(matches!(reply, Reply::Monitoring { .. }), "{reply:?}");
    // The monitor reads nothing while far more samples are published than
    // any buffer holds; publishing returns at once each time.
    const TOTAL: u64 = 20_000;
    for tick in 1..=TOTAL {
        server.publish(sample(tick));
    }
    let mut seen = 0u64;
    let last = loop {
        match conn.feed().await.unwrap().expect("a line") {
            Feed::Sample(s) => {
                seen += 1;
                if s.tick == TOTAL {
                    break s;
                }
            }
            Feed::End { why } => panic!("ended early: {why}"),
        }
    };
    assert!(last.dropped > 0, "nothing was dropped of {TOTAL}");
    assert_eq!(seen + last.dropped, TOTAL, "every sample seen or counted");
    let path = server.path().to_owned();
    server.close("done").await;
    assert_eq!(
        conn.feed().await.unwrap(),
        Some(Feed::End { why: "done".into() })
    );
    assert!(!path.exists(), "the socket is removed at the end");
}

#[tokio::test]
async fn what_is_not_a_request_is_answered_with_what_is_wrong() {
    let (server, _port) = holder("garbage").await;
    for (line, want) in [
        ("hello\n".to_owned(), "not a request"),
        ("{\"request\":\"launch\"}\n".to_owned(), "not a request"),
        (format!("{}\n", "x".repeat(20_000)), "longer than"),
    ] {
        let stream = tokio::net::UnixStream::connect(server.path())
            .await
            .unwrap();
        let (r, mut w) = stream.into_split();
        w.write_all(line.as_bytes()).await.unwrap();
        let mut answer = String::new();
        BufReader::new(r).read_line(&mut answer).await.unwrap();
        let reply: Reply = serde_json::from_str(&answer).expect("a reply");
        match reply {
            Reply::Failed { error, link, .. } => {
                assert!(error.contains(want), "{error}");
                assert!(!link);
            }
            other => panic!("{other:?}"),
        }
    }
}

#[tokio::test]
async fn stop_and_estop_are_forwarded_and_answered_with_the_devices_state() {
    let (server, port) = holder("forward").await;
    let mut conn = Connection::open(&port).await.unwrap().expect("a holder");
    match conn.request(Request::Stop).await.unwrap() {
        Reply::Done { status, holder } => {
            assert_eq!(status.state, State::Idle);
            assert_eq!(holder, "test holder");
        }
        other => panic!("{other:?}"),
    }
    assert!(server.asked().stop && !server.asked().estop);
    let mut conn = Connection::open(&port).await.unwrap().expect("a holder");
    match conn.request(Request::Estop).await.unwrap() {
        Reply::Done { status, .. } => {
            assert_eq!(status.state, State::Faulted);
            assert_eq!(status.setpoint_mt, [0.0; 3]);
        }
        other => panic!("{other:?}"),
    }
    assert!(server.asked().estop);
    drop(server);
    assert!(
        Connection::open(&port).await.unwrap().is_none(),
        "no holder once it is gone"
    );
}

#[tokio::test]
async fn an_emergency_stop_overtakes_a_request_waiting_for_its_reply() {
    // The status request's first frame is lost: it waits a whole reply
    // timeout before it is sent again.
    let knobs = Knobs {
        drop_once: vec!["GetStatus"],
        ..Knobs::default()
    };
    let seen = knobs.seen.clone();
    let options = Options {
        timeout: std::time::Duration::from_secs(3),
        silence: std::time::Duration::from_secs(30),
        ..Options::default()
    };
    let client = Arc::new(
        Client::connect(memory_device(knobs), options)
            .await
            .unwrap(),
    );
    let c = client.clone();
    let status = tokio::spawn(async move { c.status().await });
    // Let the status go out (and be lost) first.
    tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    client.emergency_stop().await.expect("estop acknowledged");
    assert!(
        !status.is_finished(),
        "the emergency stop was answered while the status still waited"
    );
    let s = status
        .await
        .unwrap()
        .expect("status after the retransmission");
    assert_eq!(s.state, State::Faulted);
    // Heartbeats may come in between; the order of the two is the point.
    let seen: Vec<String> = seen
        .lock()
        .unwrap()
        .iter()
        .filter(|k| *k != "Heartbeat")
        .cloned()
        .collect();
    assert_eq!(
        seen.iter().rev().take(2).collect::<Vec<_>>(),
        ["GetStatus", "EmergencyStop"],
        "the device got the emergency stop before the status it was sent after: {seen:?}"
    );
}
