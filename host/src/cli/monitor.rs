//! `helmsman monitor`: a live view of what the device does (setpoints,
//! currents, state, segment and progress, faults).
//!
//! Beside a `run` or `set` that holds the port it reads the telemetry that
//! command receives, through its control socket; on a free port it opens
//! the port itself, subscribes, and serves the control socket in turn (so
//! `stop` and `estop` still reach the device). On a terminal it draws a
//! full-screen view; otherwise, or with `--json`, it prints one JSON line
//! per sample.

use std::collections::VecDeque;
use std::io::{IsTerminal, Write};
use std::sync::Arc;
use std::time::Duration;

use helmsman_host::client::{Client, Event};
use helmsman_host::control::{self, Feed, MonitorSample, Reply, Request, Server};
use helmsman_host::{explain, text};
use helmsman_protocol::{Info, State};
use ratatui::crossterm::event::{self, Event as TermEvent, KeyCode, KeyEventKind, KeyModifiers};
use ratatui::layout::{Constraint, Layout};
use ratatui::style::{Color, Style};
use ratatui::symbols::Marker;
use ratatui::text::Line;
use ratatui::widgets::{Axis, Block, Chart, Dataset, Gauge, GraphType, Paragraph, Row, Table};
use ratatui::Frame;
use tokio::sync::{broadcast, mpsc};

use super::device::connect_watching;
use super::signals::Signals;
use super::{Code, Failure, PortArgs};

/// What ends a monitor besides q, Ctrl-C and the holder's end.
#[derive(Debug, Clone, Copy, Default)]
pub struct Bounds {
    /// Watch for this long.
    pub duration: Option<Duration>,
    /// Stop after this many samples.
    pub samples: Option<u64>,
}

/// Where the samples come from.
enum Source {
    /// The helmsman that holds the port, through its control socket.
    Holder {
        conn: control::Connection,
        holder: String,
    },
    /// The port itself.
    Direct(Box<Direct>),
}

/// A monitor that holds the port itself.
struct Direct {
    client: Arc<Client>,
    events: broadcast::Receiver<Event>,
    server: Option<Server>,
    tick_hz: f64,
    first_tick: Option<u64>,
    fault: Option<String>,
    dropped: u64,
}

/// The next thing a source says.
enum Next {
    Sample(MonitorSample),
    /// The holder ended, saying why.
    End(String),
}

impl Source {
    async fn open(args: &PortArgs, telemetry_hz: u16) -> Result<Source, Failure> {
        let port = text::printable(&args.port).into_owned();
        let link = |e: control::ControlError| Failure::new(Code::Link, e.to_string());
        if let Some(mut conn) = control::Connection::open(&args.port).await.map_err(link)? {
            return match conn.request(Request::Monitor).await.map_err(link)? {
                Reply::Monitoring { holder } => Ok(Source::Holder {
                    conn,
                    holder: text::printable(&holder).into_owned(),
                }),
                Reply::Failed { holder, error, .. } => Err(Failure::new(
                    Code::Link,
                    format!(
                        "{} holds {port} but would not stream its telemetry: {}",
                        text::printable(&holder),
                        text::printable(&error)
                    ),
                )),
                Reply::Done { .. } => Err(Failure::new(
                    Code::Link,
                    format!("the helmsman holding {port} answered a monitor with a status; is it the same version?"),
                )),
            };
        }
        let client = Arc::new(connect_watching(args).await?);
        if client.info().capabilities & Info::CAP_TELEMETRY == 0 {
            return Err(Failure::new(
                Code::Refused,
                format!("the device on {port} sends no telemetry (it lacks the `telemetry` capability); `helmsman status --port {port}` asks it instead"),
            ));
        }
        let events = client.events();
        let status = client
            .status()
            .await
            .map_err(|e| Failure::client(&args.port, e))?;
        client
            .subscribe(telemetry_hz)
            .await
            .map_err(|e| Failure::client(&args.port, e))?;
        let holder = format!("helmsman monitor (pid {})", std::process::id());
        // While this monitor holds the port, `stop` and `estop` from a
        // third terminal go through it.
        let server = Server::bind(&args.port, client.clone(), holder)
            .map_err(|e| note!("warning: no control socket, so `helmsman stop` cannot reach the device while this monitor holds the port: {e}"))
            .ok();
        Ok(Source::Direct(Box::new(Direct {
            tick_hz: f64::from(client.info().tick_hz.max(1)),
            client,
            events,
            server,
            first_tick: None,
            fault: status.fault.map(|f| explain::fault(&f.fault)),
            dropped: 0,
        })))
    }

    /// Where the samples come from, in words.
    fn describe(&self) -> String {
        match self {
            Source::Holder { holder, .. } => format!("through {holder}"),
            Source::Direct(_) => "on the port".into(),
        }
    }

    async fn next(&mut self, port: &str) -> Result<Next, Failure> {
        match self {
            Source::Holder { conn, holder } => match conn.feed().await {
                Ok(Some(Feed::Sample(s))) => Ok(Next::Sample(s)),
                Ok(Some(Feed::End { why })) => Ok(Next::End(format!(
                    "{holder} ended: {}",
                    text::printable(&why)
                ))),
                Ok(None) => Err(Failure::new(
                    Code::Link,
                    format!("{holder}, which held {port}, went away without a word (killed?); the device's watchdog ramps the fields down"),
                )),
                Err(e) => Err(Failure::new(Code::Link, e.to_string())),
            },
            Source::Direct(d) => d.next(port).await,
        }
    }

    /// Ends the subscription of a monitor that holds the port.
    async fn close(self) {
        if let Source::Direct(d) = self {
            // Best effort: the device stops sending when the link goes too.
            let _ = d.client.subscribe(0).await;
            if let Some(s) = d.server {
                s.close("the monitor that held the port quit").await;
            }
        }
    }
}

impl Direct {
    async fn next(&mut self, port: &str) -> Result<Next, Failure> {
        loop {
            match self.events.recv().await {
                Ok(Event::Telemetry { sample, .. }) => {
                    if sample.state != State::Faulted {
                        self.fault = None;
                    }
                    let t0 = *self.first_tick.get_or_insert(sample.tick);
                    let s = MonitorSample {
                        t_s: (sample.tick as f64 - t0 as f64) / self.tick_hz,
                        tick: sample.tick,
                        state: sample.state,
                        segment: sample.segment,
                        label: None,
                        progress: None,
                        setpoint_mt: sample.setpoint_mt,
                        current_a: sample.current_a,
                        fault: self.fault.clone(),
                        dropped: self.dropped,
                    };
                    if let Some(server) = &self.server {
                        server.publish(s.clone());
                    }
                    return Ok(Next::Sample(s));
                }
                Ok(Event::Fault { record, .. }) => self.fault = Some(explain::fault(&record.fault)),
                Ok(Event::Closed(why)) => return Err(Failure::client(port, why.into())),
                Err(broadcast::error::RecvError::Lagged(n)) => self.dropped += n,
                Err(broadcast::error::RecvError::Closed) => {
                    return Err(Failure::client(
                        port,
                        self.client
                            .link_error()
                            .unwrap_or_else(|| {
                                helmsman_host::client::LinkError::Disconnected(
                                    "client closed".into(),
                                )
                            })
                            .into(),
                    ))
                }
            }
        }
    }
}

/// Runs the monitor until q, Ctrl-C (or another stop signal), `bounds`, or
/// the holder's end.
pub async fn monitor(
    args: &PortArgs,
    telemetry_hz: u16,
    bounds: Bounds,
    json: bool,
) -> Result<Code, Failure> {
    let signals = Signals::install()?;
    let mut source = Source::open(args, telemetry_hz).await?;
    let port = text::printable(&args.port).into_owned();
    let json = json || !std::io::stdout().is_terminal();
    let mut screen = if json {
        None
    } else {
        match Screen::open(format!("{port} {}", source.describe())) {
            Ok(s) => Some(s),
            Err(e) => {
                source.close().await;
                return Err(Failure::new(
                    Code::Usage,
                    format!(
                        "cannot take over the terminal ({e}); pass --json for one line per sample"
                    ),
                ));
            }
        }
    };
    let mut keys = screen.as_ref().map(|_| keys());
    let deadline = bounds.duration.map(|d| tokio::time::Instant::now() + d);
    let mut count = 0u64;
    let mut out = std::io::stdout();
    let ended: Result<Option<String>, Failure> = loop {
        tokio::select! {
            next = source.next(&args.port) => match next {
                Ok(Next::Sample(s)) => {
                    count += 1;
                    match &mut screen {
                        Some(screen) => screen.show(s),
                        None => {
                            let line = serde_json::to_string(&s).unwrap_or_default();
                            // A reader that went away (`| head`) ends the monitor.
                            if writeln!(out, "{line}").and_then(|()| out.flush()).is_err() {
                                break Ok(None);
                            }
                        }
                    }
                    if bounds.samples.is_some_and(|n| count >= n) {
                        break Ok(None);
                    }
                }
                Ok(Next::End(why)) => break Ok(Some(why)),
                Err(f) => break Err(f),
            },
            () = async { tokio::time::sleep_until(deadline.expect("deadline")).await }, if deadline.is_some() => break Ok(None),
            _ = signals.received(1) => break Ok(None),
            _ = async { keys.as_mut().expect("keys").recv().await }, if keys.is_some() => break Ok(None),
        }
    };
    // The terminal first, so that what follows is readable.
    drop(screen);
    source.close().await;
    let why = ended?;
    if let Some(why) = why {
        note!("{why}");
    }
    if count == 0 && bounds.samples.is_some() {
        note!("no sample arrived");
    }
    Ok(Code::Ok)
}

/// Reads the keyboard on a thread of its own (crossterm blocks): a message
/// for q, Q, Esc or Ctrl-C. The thread ends when the receiver goes.
fn keys() -> mpsc::UnboundedReceiver<()> {
    let (tx, rx) = mpsc::unbounded_channel();
    std::thread::spawn(move || {
        while !tx.is_closed() {
            if !event::poll(Duration::from_millis(100)).unwrap_or(false) {
                continue;
            }
            let Ok(TermEvent::Key(k)) = event::read() else {
                continue;
            };
            let quit = k.kind == KeyEventKind::Press
                && (matches!(k.code, KeyCode::Char('q' | 'Q') | KeyCode::Esc)
                    || (k.code == KeyCode::Char('c')
                        && k.modifiers.contains(KeyModifiers::CONTROL)));
            if quit && tx.send(()).is_err() {
                return;
            }
        }
    });
    rx
}

/// The full-screen view; the terminal is restored when it is dropped (and
/// by ratatui's panic hook on a panic).
struct Screen {
    terminal: ratatui::DefaultTerminal,
    view: View,
    drawn: Option<tokio::time::Instant>,
}

impl Screen {
    fn open(title: String) -> std::io::Result<Screen> {
        let terminal = ratatui::try_init().inspect_err(|_| ratatui::restore())?;
        let mut screen = Screen {
            terminal,
            view: View::new(title),
            drawn: None,
        };
        screen.draw();
        Ok(screen)
    }

    /// Takes a sample, and redraws at most 25 times a second.
    fn show(&mut self, s: MonitorSample) {
        self.view.push(s);
        let due = self
            .drawn
            .is_none_or(|t| t.elapsed() >= Duration::from_millis(40));
        if due {
            self.draw();
        }
    }

    fn draw(&mut self) {
        // A failed draw leaves the last picture; the next one may succeed.
        let _ = self.terminal.draw(|f| self.view.render(f));
        self.drawn = Some(tokio::time::Instant::now());
    }
}

impl Drop for Screen {
    fn drop(&mut self) {
        ratatui::restore();
    }
}

/// How many seconds of setpoints the chart shows.
const CHART_S: f64 = 10.0;

/// The most points the chart keeps.
const CHART_POINTS: usize = 2000;

/// What the view shows: the last sample and the recent setpoints.
struct View {
    title: String,
    last: Option<MonitorSample>,
    history: VecDeque<(f64, [f32; 3])>,
    samples: u64,
}

impl View {
    fn new(title: String) -> View {
        View {
            title,
            last: None,
            history: VecDeque::new(),
            samples: 0,
        }
    }

    fn push(&mut self, s: MonitorSample) {
        self.samples += 1;
        // Time going back (a new program's start) starts the chart anew.
        if self.history.back().is_some_and(|(t, _)| *t > s.t_s) {
            self.history.clear();
        }
        self.history.push_back((s.t_s, s.setpoint_mt));
        while self.history.len() > CHART_POINTS
            || self
                .history
                .front()
                .is_some_and(|(t, _)| *t < s.t_s - CHART_S)
        {
            self.history.pop_front();
        }
        self.last = Some(s);
    }

    fn render(&self, f: &mut Frame) {
        let outer = Block::bordered().title(format!(" helmsman monitor: {} ", self.title));
        let area = outer.inner(f.area());
        f.render_widget(outer, f.area());
        let [head, gauge, table, chart, foot] = Layout::vertical([
            Constraint::Length(2),
            Constraint::Length(1),
            Constraint::Length(4),
            Constraint::Min(3),
            Constraint::Length(1),
        ])
        .areas(area);
        let Some(s) = &self.last else {
            f.render_widget(Paragraph::new("waiting for the first sample..."), head);
            f.render_widget(Paragraph::new("q or Ctrl-C quits"), foot);
            return;
        };
        let segment = match (s.segment, &s.label) {
            (Some(i), Some(l)) => format!("segment {i} ({})", text::printable(l)),
            (Some(i), None) => format!("segment {i}"),
            (None, _) => "no segment playing".into(),
        };
        let fault = match &s.fault {
            Some(f) => format!("fault: {f}"),
            None if s.state == State::Faulted => "fault latched".into(),
            None => "no fault".into(),
        };
        let state_style = match s.state {
            State::Faulted => Style::new().fg(Color::Red),
            State::Idle => Style::new(),
            _ => Style::new().fg(Color::Yellow),
        };
        f.render_widget(
            Paragraph::new(vec![
                Line::styled(
                    format!(
                        "{:?}   {segment}   t {:.3} s   tick {}",
                        s.state, s.t_s, s.tick
                    ),
                    state_style,
                ),
                Line::from(fault),
            ]),
            head,
        );
        match s.progress {
            Some(p) => f.render_widget(
                Gauge::default()
                    .ratio(p.clamp(0.0, 1.0))
                    .label(format!("{:.0} % of the program", p.clamp(0.0, 1.0) * 100.0)),
                gauge,
            ),
            None => f.render_widget(Paragraph::new("progress: no program known here"), gauge),
        }
        let rows = ["x", "y", "z"].iter().enumerate().map(|(i, axis)| {
            Row::new(vec![
                axis.to_string(),
                format!("{:9.3}", s.setpoint_mt[i]),
                format!("{:9.3}", s.current_a[i]),
            ])
        });
        f.render_widget(
            Table::new(
                rows,
                [
                    Constraint::Length(5),
                    Constraint::Length(14),
                    Constraint::Length(14),
                ],
            )
            .header(Row::new(vec!["axis", "setpoint mT", "current A"])),
            table,
        );
        let series: Vec<Vec<(f64, f64)>> = (0..3)
            .map(|i| {
                self.history
                    .iter()
                    .map(|(t, b)| (*t, f64::from(b[i])))
                    .collect()
            })
            .collect();
        let peak = self
            .history
            .iter()
            .flat_map(|(_, b)| b.iter().map(|v| f64::from(v.abs())))
            .fold(1.0f64, f64::max);
        let (t1, t0) = (s.t_s, s.t_s - CHART_S);
        let colours = [Color::Red, Color::Green, Color::Blue];
        let datasets = series
            .iter()
            .zip(["x", "y", "z"])
            .zip(colours)
            .map(|((data, name), colour)| {
                Dataset::default()
                    .name(name)
                    .marker(Marker::Braille)
                    .graph_type(GraphType::Line)
                    .style(Style::new().fg(colour))
                    .data(data)
            })
            .collect();
        f.render_widget(
            Chart::new(datasets)
                .block(Block::bordered().title(" setpoints, mT, last 10 s "))
                .x_axis(
                    Axis::default()
                        .bounds([t0, t1])
                        .labels([format!("{t0:.1} s"), format!("{t1:.1} s")]),
                )
                .y_axis(Axis::default().bounds([-peak, peak]).labels([
                    format!("{:.1}", -peak),
                    "0".to_owned(),
                    format!("{peak:.1}"),
                ])),
            chart,
        );
        f.render_widget(
            Paragraph::new(format!(
                "{} samples, {} dropped (read too slowly)   q or Ctrl-C quits",
                self.samples, s.dropped
            )),
            foot,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::backend::TestBackend;
    use ratatui::Terminal;

    fn sample(t_s: f64, state: State, by: f32) -> MonitorSample {
        MonitorSample {
            t_s,
            tick: (t_s * 1000.0) as u64,
            state,
            segment: Some(0),
            label: Some("hold".into()),
            progress: Some(0.25),
            setpoint_mt: [0.0, by, 0.0],
            current_a: [0.0, 3.83, 0.0],
            fault: None,
            dropped: 2,
        }
    }

    fn screen_text(view: &View) -> String {
        let mut t = Terminal::new(TestBackend::new(90, 24)).unwrap();
        t.draw(|f| view.render(f)).unwrap();
        let buffer = t.backend().buffer();
        (0..buffer.area.height)
            .map(|y| {
                (0..buffer.area.width)
                    .map(|x| buffer[(x, y)].symbol())
                    .collect::<String>()
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    #[test]
    fn the_view_shows_the_last_sample() {
        let mut v = View::new("/dev/pts/9 on the port".into());
        assert!(screen_text(&v).contains("waiting for the first sample"));
        v.push(sample(1.0, State::Running, 4.0));
        v.push(sample(1.5, State::Running, 5.0));
        let text = screen_text(&v);
        for want in [
            "Running",
            "segment 0 (hold)",
            "25 % of the program",
            "5.000",
            "3.830",
            "2 samples, 2 dropped",
        ] {
            assert!(text.contains(want), "no {want:?} in\n{text}");
        }
        let mut faulted = sample(2.0, State::Faulted, 0.0);
        faulted.fault = Some("emergency stop".into());
        v.push(faulted);
        assert!(screen_text(&v).contains("fault: emergency stop"));
    }

    #[test]
    fn the_chart_keeps_the_last_seconds_and_restarts_when_time_goes_back() {
        let mut v = View::new(String::new());
        for i in 0..3000 {
            v.push(sample(f64::from(i) * 0.01, State::Running, 1.0));
        }
        let (first, last) = (v.history.front().unwrap().0, v.history.back().unwrap().0);
        assert!(last - first <= CHART_S, "{first}..{last}");
        assert!(v.history.len() <= CHART_POINTS);
        v.push(sample(0.0, State::Armed, 0.0));
        assert_eq!(v.history.len(), 1);
    }
}
