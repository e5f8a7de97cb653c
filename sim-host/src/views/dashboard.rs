//! The dashboard: a web page served from the binary (axum; HTML, JS and CSS embedded, no CDN)
//! with a WebSocket that streams the run.
//!
//! ```text
//! physics thread --RunRecord (SPSC, exists for RUN.csv)--> log task: Tap::record
//!                                                            decimate, events, jitter bins
//!                                             every 33 ms:  Tap::publish --> Hub
//! Hub: history (Mutex, tokio side only) + broadcast channel --> one task per browser
//! ```
//! The physics thread does nothing more than without a dashboard (the record queue it
//! already fills for the log; with a dashboard and no log it fills it for the tap). The tap
//! runs in the log task; the server on its own thread and runtime. A browser that reads too
//! slowly lags the broadcast channel and is sent the whole state again instead: nobody
//! waits for it.
use super::{Decimator, Event, EventDetector, Origin, Point};
use crate::hil::session::{LinkCounters, RunRecord};
use crate::hil::CounterSnapshot;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::State;
use axum::http::header;
use axum::response::IntoResponse;
use axum::routing::get;
use axum::Router;
use serde::Serialize;
use serde_json::json;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::broadcast;

const INDEX_HTML: &str = include_str!("assets/index.html");
const APP_JS: &str = include_str!("assets/app.js");
const STYLE_CSS: &str = include_str!("assets/style.css");

/// Display rate of the live stream.
pub const PUBLISH_INTERVAL: Duration = Duration::from_millis(33);
/// Flight-time spacing of the history's points (50 per simulated second).
pub const HISTORY_INTERVAL_S: f64 = 0.02;
/// The history stops growing past this many points (an hour of flight); the latest point
/// and the link panel keep updating.
pub const MAX_HISTORY: usize = 180_000;
/// Messages a browser may fall behind before it is sent the whole state again.
const CHANNEL_DEPTH: usize = 32;

/// Upper edges of the tick-lateness histogram's bins, us (the last bin is open).
pub const JITTER_EDGES_US: [f64; 11] = [
    5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0, 10000.0,
];

/// Link health as the page shows it.
#[derive(Clone, Debug, Default, Serialize)]
pub struct LinkView {
    pub pace: &'static str,
    /// The run's link counters, as the run summary reports them.
    #[serde(flatten)]
    pub counters: CounterSnapshot,
    /// Frames without an answer (sent - received) plus frames the sender queue dropped.
    pub dropped: u64,
    /// Over the last second of wall time.
    pub frame_rate_hz: f64,
    pub command_rate_hz: f64,
    /// Frame-to-command latency over the last publish interval (mean, max) and the run, us.
    pub latency_us: Option<f64>,
    pub latency_max_us: Option<f64>,
    pub latency_run_us: Option<f64>,
    /// Tick lateness histogram (realtime): counts per bin of [`JITTER_EDGES_US`] + open bin.
    pub jitter_counts: Option<Vec<u64>>,
    pub jitter_edges_us: &'static [f64],
    pub failsafe: bool,
    pub board_flags: Option<u8>,
    /// Wall seconds since the tap's first record.
    pub wall_s: f64,
}

struct Shared {
    meta: serde_json::Value,
    points: Vec<Point>,
    events: Vec<Event>,
    latest: Option<Point>,
    link: Option<LinkView>,
    done: bool,
}

/// What the server and the tap share.
pub struct Hub {
    shared: Mutex<Shared>,
    tx: broadcast::Sender<Arc<str>>,
    clients: AtomicUsize,
    /// Set when the server stops: every WebSocket task ends.
    closing: tokio::sync::watch::Sender<bool>,
}

impl Hub {
    fn new(meta: serde_json::Value) -> Arc<Hub> {
        Arc::new(Hub {
            shared: Mutex::new(Shared {
                meta,
                points: Vec::new(),
                events: Vec::new(),
                latest: None,
                link: None,
                done: false,
            }),
            tx: broadcast::channel(CHANNEL_DEPTH).0,
            clients: AtomicUsize::new(0),
            closing: tokio::sync::watch::channel(false).0,
        })
    }

    /// The whole state as one message (`type: "snapshot"`).
    pub fn snapshot_json(&self) -> String {
        let s = self.shared.lock().unwrap_or_else(|e| e.into_inner());
        json!({
            "type": "snapshot",
            "meta": s.meta,
            "points": s.points,
            "events": s.events,
            "latest": s.latest,
            "link": s.link,
            "done": s.done,
        })
        .to_string()
    }

    /// A recorded flight: the whole history at once, finished.
    pub fn load(&self, points: Vec<Point>, events: Vec<Event>) {
        let mut s = self.shared.lock().unwrap_or_else(|e| e.into_inner());
        s.latest = points.last().cloned();
        s.points = points;
        s.events = events;
        s.done = true;
    }

    /// Browsers connected now.
    pub fn clients(&self) -> usize {
        self.clients.load(Ordering::Relaxed)
    }
}

/// Decimates a run's records on the tokio side and publishes them to the hub.
pub struct Tap {
    hub: Arc<Hub>,
    counters: Arc<LinkCounters>,
    realtime: bool,
    origin: Option<Origin>,
    decimator: Decimator,
    detector: EventDetector,
    pending_points: Vec<Point>,
    pending_events: Vec<Event>,
    latest: Option<Point>,
    jitter: [u64; JITTER_EDGES_US.len() + 1],
    started: Option<Instant>,
    last_publish: Option<Instant>,
    /// (wall, frames_sent, commands_received) a second ago, for the rates.
    rate_window: std::collections::VecDeque<(Instant, u64, u64)>,
    last_latency: (u64, u64),
}

fn jitter_bin(us: f64) -> usize {
    JITTER_EDGES_US
        .iter()
        .position(|&e| us < e)
        .unwrap_or(JITTER_EDGES_US.len())
}

impl Tap {
    pub fn new(hub: Arc<Hub>, counters: Arc<LinkCounters>, realtime: bool) -> Tap {
        Tap {
            hub,
            counters,
            realtime,
            origin: None,
            decimator: Decimator::new(HISTORY_INTERVAL_S),
            detector: EventDetector::default(),
            pending_points: Vec::new(),
            pending_events: Vec::new(),
            latest: None,
            jitter: [0; JITTER_EDGES_US.len() + 1],
            started: None,
            last_publish: None,
            rate_window: Default::default(),
            last_latency: (0, 0),
        }
    }

    /// One record from the physics thread (every frame's).
    pub fn record(&mut self, r: &RunRecord) {
        self.started.get_or_insert_with(Instant::now);
        let t = &r.truth;
        let origin = *self
            .origin
            .get_or_insert_with(|| Origin::new(t.r_ecf_m, t.lat_deg, t.lon_deg));
        let p = Point::of_run_record(r, &origin, self.realtime);
        if self.realtime {
            self.jitter[jitter_bin(r.lateness_us)] += 1;
        }
        self.pending_events.extend(self.detector.push(&p));
        if self.decimator.keep(p.t) {
            self.pending_points.push(p.clone());
        }
        self.latest = Some(p);
    }

    fn link_view(&mut self, now: Instant) -> LinkView {
        let c = &self.counters;
        let g = |a: &std::sync::atomic::AtomicU64| a.load(Ordering::Relaxed);
        let counters = CounterSnapshot::of(c);
        let (frames, commands) = (counters.frames_sent, counters.commands_received);
        self.rate_window.push_back((now, frames, commands));
        while self
            .rate_window
            .front()
            .is_some_and(|(t, _, _)| now.duration_since(*t) > Duration::from_secs(1))
        {
            self.rate_window.pop_front();
        }
        let (t0, f0, c0) = self
            .rate_window
            .front()
            .copied()
            .unwrap_or((now, frames, commands));
        let dt = now.duration_since(t0).as_secs_f64();
        let rate = |n: u64, n0: u64| if dt > 0.05 { (n - n0) as f64 / dt } else { 0.0 };
        let (sum, count) = (g(&c.latency_sum_ns), g(&c.latency_count));
        let (s0, n0) = std::mem::replace(&mut self.last_latency, (sum, count));
        let max_ns = c.latency_max_ns.swap(0, Ordering::Relaxed);
        let flags = self.latest.as_ref().and_then(|p| p.flags);
        LinkView {
            pace: if self.realtime {
                "realtime"
            } else {
                "lockstep"
            },
            dropped: frames.saturating_sub(commands) + counters.tx_overflow,
            frame_rate_hz: rate(frames, f0),
            command_rate_hz: rate(commands, c0),
            latency_us: (count > n0).then(|| (sum - s0) as f64 / (count - n0) as f64 / 1e3),
            latency_max_us: (count > n0).then(|| max_ns as f64 / 1e3),
            latency_run_us: (count > 0).then(|| sum as f64 / count as f64 / 1e3),
            jitter_counts: self.realtime.then(|| self.jitter.to_vec()),
            jitter_edges_us: &JITTER_EDGES_US,
            failsafe: flags.is_some_and(|f| f & protocol::status::FAILSAFE != 0),
            board_flags: flags,
            wall_s: self
                .started
                .map(|s| now.duration_since(s).as_secs_f64())
                .unwrap_or(0.0),
            counters,
        }
    }

    /// Publish if the display interval has passed (call it as often as convenient).
    pub fn publish_due(&mut self) {
        let now = Instant::now();
        if self
            .last_publish
            .is_some_and(|t| now.duration_since(t) < PUBLISH_INTERVAL)
        {
            return;
        }
        self.publish(now, false);
    }

    /// The run is over: publish what is left, marked done.
    pub fn finish(&mut self) {
        self.publish(Instant::now(), true);
    }

    fn publish(&mut self, now: Instant, done: bool) {
        self.last_publish = Some(now);
        let link = self.link_view(now);
        let points = std::mem::take(&mut self.pending_points);
        let events = std::mem::take(&mut self.pending_events);
        let msg = {
            let mut s = self.hub.shared.lock().unwrap_or_else(|e| e.into_inner());
            let first = s.points.len();
            let room = MAX_HISTORY.saturating_sub(first);
            let points = &points[..points.len().min(room)];
            s.points.extend_from_slice(points);
            s.events.extend_from_slice(&events);
            s.latest = self.latest.clone();
            s.link = Some(link.clone());
            s.done = done;
            json!({
                "type": "update",
                "first": first,
                "points": points,
                "events": events,
                "latest": s.latest,
                "link": link,
                "done": done,
            })
            .to_string()
        };
        // No browser: nothing to send (the history is kept for the next one).
        let _ = self.hub.tx.send(msg.into());
    }
}

async fn index() -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "text/html; charset=utf-8")],
        INDEX_HTML,
    )
}

async fn app_js() -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "text/javascript; charset=utf-8")],
        APP_JS,
    )
}

async fn style_css() -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "text/css; charset=utf-8")],
        STYLE_CSS,
    )
}

async fn state(State(hub): State<Arc<Hub>>) -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "application/json")],
        hub.snapshot_json(),
    )
}

async fn ws(upgrade: WebSocketUpgrade, State(hub): State<Arc<Hub>>) -> impl IntoResponse {
    upgrade.on_upgrade(move |socket| client(socket, hub))
}

async fn client(mut socket: WebSocket, hub: Arc<Hub>) {
    hub.clients.fetch_add(1, Ordering::Relaxed);
    // Subscribe before the snapshot: an update racing it repeats points the page already
    // has, which it drops by their index ("first").
    let mut rx = hub.tx.subscribe();
    let mut closing = hub.closing.subscribe();
    let mut msg: String = hub.snapshot_json();
    loop {
        if socket.send(Message::Text(msg.into())).await.is_err() {
            break;
        }
        let next = loop {
            tokio::select! {
                m = rx.recv() => break match m {
                    Ok(s) => Some(s.to_string()),
                    Err(broadcast::error::RecvError::Lagged(_)) => Some(hub.snapshot_json()),
                    Err(broadcast::error::RecvError::Closed) => None,
                },
                m = socket.recv() => match m {
                    Some(Ok(Message::Close(_))) | Some(Err(_)) | None => break None,
                    Some(Ok(_)) => {}
                },
                _ = closing.changed() => break None,
            }
        };
        match next {
            Some(m) => msg = m,
            None => break,
        }
    }
    let _ = socket.send(Message::Close(None)).await;
    hub.clients.fetch_sub(1, Ordering::Relaxed);
}

/// A running dashboard server.
pub struct Dashboard {
    pub addr: SocketAddr,
    pub hub: Arc<Hub>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Dashboard {
    /// Bind `addr` (e.g. `127.0.0.1:8080`; port 0 picks a free one) and serve the page on a
    /// thread of its own, pinned to `cpus` if given (a realtime run's I/O CPUs).
    pub fn start(
        addr: &str,
        meta: serde_json::Value,
        cpus: Option<Vec<usize>>,
    ) -> anyhow::Result<Dashboard> {
        let listener = std::net::TcpListener::bind(addr)
            .map_err(|e| anyhow::anyhow!("dashboard: cannot listen on {addr}: {e}"))?;
        listener.set_nonblocking(true)?;
        let local = listener.local_addr()?;
        let hub = Hub::new(meta);
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
        let app = Router::new()
            .route("/", get(index))
            .route("/app.js", get(app_js))
            .route("/style.css", get(style_css))
            .route("/state", get(state))
            .route("/ws", get(ws))
            .with_state(hub.clone());
        let thread = std::thread::Builder::new()
            .name("dashboard".into())
            .spawn(move || {
                if let Some(c) = cpus {
                    let _ = crate::hil::clock::pin_current_thread(&c);
                }
                let rt = match tokio::runtime::Builder::new_current_thread()
                    .enable_all()
                    .build()
                {
                    Ok(rt) => rt,
                    Err(e) => {
                        eprintln!("dashboard: cannot start its runtime: {e}");
                        return;
                    }
                };
                rt.block_on(async move {
                    let listener = match tokio::net::TcpListener::from_std(listener) {
                        Ok(l) => l,
                        Err(e) => {
                            eprintln!("dashboard: {e}");
                            return;
                        }
                    };
                    let serve = axum::serve(listener, app).with_graceful_shutdown(async {
                        let _ = stop_rx.await;
                    });
                    if let Err(e) = serve.await {
                        eprintln!("dashboard: {e}");
                    }
                });
            })?;
        Ok(Dashboard {
            addr: local,
            hub,
            stop: Some(stop_tx),
            thread: Some(thread),
        })
    }

    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Wait until a browser is connected (or `timeout`); true if one is.
    pub fn wait_for_client(&self, timeout: Duration) -> bool {
        let t0 = Instant::now();
        while self.hub.clients() == 0 {
            if t0.elapsed() > timeout {
                return false;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        true
    }

    /// Serve until the process ends (`view`).
    pub fn serve_forever(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Dashboard {
    fn drop(&mut self) {
        // Close the WebSockets and stop accepting; the thread ends on its own (not joined:
        // a browser that never reads must not hold the process up).
        self.hub.closing.send_replace(true);
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
    }
}

/// The dashboard options of `run` and `demo`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct DashboardArgs {
    /// Serve the live dashboard on this address (e.g. 127.0.0.1:8080; port 0: any free one,
    /// the URL is printed on stderr).
    #[arg(long, value_name = "ADDR")]
    pub dashboard: Option<String>,
    /// Before flying, wait up to this many seconds for a browser to open the dashboard.
    #[arg(long, value_name = "SECONDS", requires = "dashboard")]
    pub dashboard_wait_s: Option<f64>,
    /// After the run, keep serving the dashboard this many seconds.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 0.0,
        requires = "dashboard"
    )]
    pub dashboard_hold_s: f64,
}

impl DashboardArgs {
    /// Start the dashboard if asked for; prints its URL on stderr and waits for a browser
    /// if told to.
    pub fn start(
        &self,
        meta: serde_json::Value,
        cpus: Option<Vec<usize>>,
    ) -> anyhow::Result<Option<Dashboard>> {
        let Some(addr) = &self.dashboard else {
            return Ok(None);
        };
        let d = Dashboard::start(addr, meta, cpus)?;
        eprintln!("dashboard: {}", d.url());
        if let Some(w) = self.dashboard_wait_s {
            if !(w.is_finite() && w >= 0.0) {
                anyhow::bail!("--dashboard-wait-s must be a number of seconds >= 0");
            }
            if !d.wait_for_client(Duration::from_secs_f64(w)) {
                eprintln!("dashboard: no browser within {w} s; flying anyway");
            }
        }
        Ok(Some(d))
    }

    /// After the run: hold the page up as asked, then stop the server.
    pub fn hold(&self, d: Option<Dashboard>) {
        if let Some(d) = d {
            if self.dashboard_hold_s > 0.0 && self.dashboard_hold_s.is_finite() {
                std::thread::sleep(Duration::from_secs_f64(self.dashboard_hold_s));
            }
            drop(d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jitter_bins_by_upper_edge() {
        assert_eq!(jitter_bin(0.0), 0);
        assert_eq!(jitter_bin(4.9), 0);
        assert_eq!(jitter_bin(5.0), 1);
        assert_eq!(jitter_bin(150.0), 5);
        assert_eq!(jitter_bin(1e6), JITTER_EDGES_US.len());
    }

    #[test]
    fn serves_the_page_and_a_snapshot_of_a_recorded_flight() {
        use std::io::{Read, Write};
        let d = Dashboard::start("127.0.0.1:0", json!({"mode": "recorded"}), None).unwrap();
        let pts = {
            let (flight, _) = crate::cli::simulate::build_flight("elektron-1", None).unwrap();
            let r = flight.observe();
            let o = Origin::new(r.r_ecf_m, r.lat_deg, r.lon_deg);
            vec![Point::of_record(&r, &o)]
        };
        d.hub.load(pts, vec![]);
        let get = |path: &str| {
            let mut s = std::net::TcpStream::connect(d.addr).unwrap();
            write!(
                s,
                "GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
            )
            .unwrap();
            let mut body = String::new();
            s.read_to_string(&mut body).unwrap();
            body
        };
        let page = get("/");
        assert!(page.starts_with("HTTP/1.1 200"), "{page}");
        assert!(page.contains("<script src=\"app.js\">"), "{page}");
        // No external resources: everything comes from this server.
        assert!(!page.contains("http://") && !page.contains("https://"));
        assert!(get("/app.js").contains("new WebSocket"));
        let st = get("/state");
        let body = &st[st.find("\r\n\r\n").unwrap() + 4..];
        let v: serde_json::Value = serde_json::from_str(body).unwrap();
        assert_eq!(v["type"], "snapshot");
        assert_eq!(v["done"], true);
        assert_eq!(v["points"].as_array().unwrap().len(), 1);
        assert_eq!(v["meta"]["mode"], "recorded");
    }
}
