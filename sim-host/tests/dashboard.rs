//! The live dashboard in a real browser: a realtime `demo` (the board emulator over a
//! pseudo-terminal) serves it, headless Chromium opens it through chromedriver (WebDriver),
//! and the test asserts through the page that the plots receive data, the attitude view
//! moves, the link panel shows the counters, and the screenshot is not blank.
//!
//! Needs Debian's `chromium` and `chromium-driver` (`.ci/run` installs them). Without them
//! the test fails and says so: it never passes silently.
mod common;

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A child process this test started, killed and reaped when dropped.
struct Started(Child);

impl Drop for Started {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn on_path(names: &[&str]) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| names.iter().map(move |n| d.join(n)))
        .find(|p| p.is_file())
}

fn browser() -> (PathBuf, PathBuf) {
    let chromium = on_path(&["chromium", "chromium-browser", "google-chrome"]);
    let driver = on_path(&["chromedriver"]);
    match (chromium, driver) {
        (Some(c), Some(d)) => (c, d),
        _ => panic!(
            "this test needs headless Chromium and chromedriver on PATH: install them \
             (Debian: apt-get install -y chromium chromium-driver fontconfig fonts-dejavu-core; \
             .ci/run does this)"
        ),
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// What the page shows, read through its DOM and its `window.dashboard` state.
const STATE_JS: &str = r#"
const d = window.dashboard;
const plots = {};
for (const c of document.querySelectorAll('canvas.plot')) plots[c.id] = Number(c.dataset.n || 0);
const link = {};
for (const e of document.querySelectorAll('[id^="link-"]')) link[e.id.slice(5)] = e.textContent;
const rocket = document.getElementById('rocket');
const img = rocket.getContext('2d').getImageData(0, 0, rocket.width, rocket.height).data;
let h = 0;
for (let i = 0; i < img.length; i += 4) h = (h * 31 + img[i] + 7 * img[i + 1] + 13 * img[i + 2]) % 1000000007;
return {
  messages: d.messages, points: d.points.length, connected: d.connected, done: d.done,
  t: Number(rocket.dataset.t || -1), q: rocket.dataset.q || '', rocket_hash: h,
  traj_n: Number(document.getElementById('traj').dataset.n || 0),
  plots, link, status: document.getElementById('status').textContent,
  failsafe: document.getElementById('failsafe').textContent,
  events: document.getElementById('events').children.length,
};
"#;

async fn page_state(c: &fantoccini::Client) -> serde_json::Value {
    c.execute(STATE_JS, vec![])
        .await
        .expect("reading the page's state")
}

fn num(v: &serde_json::Value) -> f64 {
    v.as_str()
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn live_dashboard_of_a_realtime_demo_in_headless_chromium() {
    let (chromium, chromedriver) = browser();
    // The demo waits for the browser before it flies, and holds the page up after.
    let mut demo = Started(
        Command::new(env!("CARGO_BIN_EXE_sim-host"))
            .args([
                "demo",
                "--dashboard",
                "127.0.0.1:0",
                "--dashboard-wait-s",
                "60",
                "--dashboard-hold-s",
                "3",
                "--json",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starting sim-host demo"),
    );
    let mut stderr = BufReader::new(demo.0.stderr.take().unwrap());
    let mut url = None;
    let mut line = String::new();
    while stderr.read_line(&mut line).unwrap_or(0) > 0 {
        if let Some(u) = line.trim().strip_prefix("dashboard: http") {
            url = Some(format!("http{u}"));
            break;
        }
        line.clear();
    }
    let url = url.expect("sim-host demo printed no dashboard URL");
    let drain = std::thread::spawn(move || {
        let mut rest = String::new();
        let _ = std::io::Read::read_to_string(&mut stderr, &mut rest);
        rest
    });

    let port = free_port();
    let _driver = Started(
        Command::new(&chromedriver)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("starting chromedriver"),
    );
    let t0 = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "chromedriver did not listen"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let profile =
        std::env::temp_dir().join(format!("sim-host-dashboard-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&profile);
    let shot_path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("dashboard.png");

    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let (s1, s2, shot) = rt.block_on(async {
        let mut caps = serde_json::Map::new();
        caps.insert(
            "goog:chromeOptions".into(),
            serde_json::json!({
                "binary": chromium,
                "args": [
                    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync", "--disable-quic", "--no-first-run",
                    format!("--user-data-dir={}", profile.display()),
                    "--window-size=1400,2400",
                ],
            }),
        );
        let c = fantoccini::ClientBuilder::new(
            hyper_util::client::legacy::connect::HttpConnector::new(),
        )
        .capabilities(caps)
        .connect(&format!("http://127.0.0.1:{port}"))
        .await
        .expect("a chromedriver session");
        c.goto(&url).await.expect("opening the dashboard");
        // Live data: wait until the flight is under way (a second of flight in the history).
        let t_wait = Instant::now();
        let s1 = loop {
            let s = page_state(&c).await;
            if s["points"].as_u64().unwrap_or(0) >= 50 && s["t"].as_f64().unwrap_or(0.0) > 1.0 {
                break s;
            }
            assert!(
                t_wait.elapsed() < Duration::from_secs(40),
                "no live data reached the page: {s}"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        };
        tokio::time::sleep(Duration::from_millis(1500)).await;
        let s2 = page_state(&c).await;
        let shot = c.screenshot().await.expect("a screenshot");
        let _ = c.close().await;
        (s1, s2, shot)
    });
    let _ = std::fs::remove_dir_all(&profile);

    // The plots receive data.
    assert!(s1["connected"].as_bool().unwrap(), "{s1}");
    assert!(s1["status"].as_str().unwrap().starts_with("LIVE"), "{s1}");
    assert!(s2["points"].as_u64() > s1["points"].as_u64(), "{s1}\n{s2}");
    assert!(
        s2["messages"].as_u64().unwrap() > s1["messages"].as_u64().unwrap() + 10,
        "{s1}\n{s2}"
    );
    for id in [
        "p-alt",
        "p-speed",
        "p-mach",
        "p-qbar",
        "p-thrust",
        "p-mass",
        "p-att",
        "p-fins",
        "p-acc",
        "p-gyr",
        "p-baro",
        "p-late",
        "p-temp",
        "p-press",
        "p-rho",
        "p-latency",
        "jitter",
    ] {
        let n1 = s1["plots"][id].as_u64().unwrap_or(0);
        let n2 = s2["plots"][id].as_u64().unwrap_or(0);
        assert!(
            n1 > 0 && n2 > n1,
            "plot {id} has no new data: {n1} then {n2}"
        );
    }
    assert!(s2["traj_n"].as_u64().unwrap() > s1["traj_n"].as_u64().unwrap());
    // The attitude view moves: another attitude drawn, other pixels.
    assert!(
        s2["t"].as_f64().unwrap() > s1["t"].as_f64().unwrap() + 0.5,
        "{s1}\n{s2}"
    );
    assert_ne!(s1["q"], s2["q"], "the rocket's attitude did not change");
    assert_ne!(
        s1["rocket_hash"], s2["rocket_hash"],
        "the rocket view did not redraw"
    );
    // The link panel shows the counters.
    let l = &s2["link"];
    assert!(num(&l["frames_sent"]) > 500.0, "{l}");
    assert!(num(&l["commands_received"]) > 500.0, "{l}");
    assert_eq!(num(&l["crc_errors"]), 0.0, "{l}");
    assert!(num(&l["frame_rate_hz"]) > 100.0, "frames at 500 Hz: {l}");
    assert!(l["latency_run_us"].as_str().unwrap().ends_with("µs"), "{l}");
    assert!(
        s2["failsafe"].as_str().unwrap().contains("board OK"),
        "{s2}"
    );
    assert!(
        s2["events"].as_u64().unwrap() >= 3,
        "liftoff, launch detected, ...: {s2}"
    );

    // The screenshot is not blank.
    std::fs::write(&shot_path, &shot).unwrap();
    let png = common::decode_png(&shot, "the screenshot");
    assert!(
        png.width >= 1000 && png.height >= 1000,
        "{}x{}",
        png.width,
        png.height
    );
    let stats = pixel_stats(&png.rgb);
    assert!(
        stats.distinct > 200,
        "screenshot has {} colours",
        stats.distinct
    );
    assert!(stats.std_dev > 10.0, "screenshot is flat: {stats:?}");

    // The run itself ended normally, its records all handed over.
    let status = demo.0.wait().unwrap();
    let mut out = String::new();
    std::io::Read::read_to_string(demo.0.stdout.as_mut().unwrap(), &mut out).unwrap();
    let err = drain.join().unwrap();
    assert!(status.success(), "demo failed: {err}");
    let summary: serde_json::Value = serde_json::from_str(out.trim()).expect(&out);
    assert_eq!(summary["log_overflow"], 0, "{summary}");
    assert!(summary["frames_sent"].as_u64().unwrap() > 5000, "{summary}");
}

#[derive(Debug)]
struct PixelStats {
    distinct: usize,
    std_dev: f64,
}

fn pixel_stats(pixels: &[[u8; 3]]) -> PixelStats {
    let mut seen = std::collections::HashSet::new();
    let (mut sum, mut sum2, mut n) = (0.0, 0.0, 0.0);
    for &rgb in pixels {
        seen.insert(rgb);
        let y = 0.3 * rgb[0] as f64 + 0.59 * rgb[1] as f64 + 0.11 * rgb[2] as f64;
        sum += y;
        sum2 += y * y;
        n += 1.0;
    }
    let mean = sum / n;
    PixelStats {
        distinct: seen.len(),
        std_dev: (sum2 / n - mean * mean).max(0.0).sqrt(),
    }
}
