//! What the browser tests share: Debian's chromium, headless, without network, driven through
//! a page's URL hooks; `--dump-dom` returns the page after its script ran and `--screenshot`
//! what it shows.
//!
//! A missing browser is a failure, not a skip: install it with `apt-get install -y chromium`
//! (`.ci/run` does), or point `FORMATION_CHROMIUM` at a Chromium binary.

#![allow(dead_code)] // each test binary uses its own part

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The browser window.
pub const WINDOW: (u32, u32) = (1280, 960);

/// The browser: `FORMATION_CHROMIUM`, or chromium / chromium-browser on the PATH.
pub fn chromium() -> PathBuf {
    if let Some(p) = std::env::var_os("FORMATION_CHROMIUM") {
        return PathBuf::from(p);
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser"] {
            let p = dir.join(name);
            if p.is_file() {
                return p;
            }
        }
    }
    panic!(
        "no Chromium found on the PATH: this test needs a real browser and fails without one. \
         Install Debian's: `apt-get update && apt-get install -y chromium` (.ci/run does), or set \
         FORMATION_CHROMIUM to a Chromium binary"
    );
}

/// Runs headless chromium on `url` with `extra` arguments and a fresh profile in `profile`;
/// returns its stdout. Kills it and fails after `limit`.
pub fn run_chromium(profile: &Path, url: &str, extra: &[String], limit: Duration) -> String {
    let mut cmd = Command::new(chromium());
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-extensions",
        "--hide-scrollbars",
        "--force-device-scale-factor=1",
    ])
    .arg(format!("--user-data-dir={}", profile.display()))
    .arg(format!("--window-size={},{}", WINDOW.0, WINDOW.1))
    .args(extra)
    .arg(url)
    .stdin(Stdio::null())
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    let mut child = cmd.spawn().unwrap_or_else(|e| panic!("cannot start {}: {e}", chromium().display()));
    // Read stdout while waiting: a large DOM would otherwise fill the pipe and stall the browser.
    let mut stdout = child.stdout.take().expect("stdout");
    let reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        std::io::Read::read_to_end(&mut stdout, &mut s).map(|_| s)
    });
    let start = Instant::now();
    loop {
        match child.try_wait().expect("wait for chromium") {
            Some(_) => break,
            None if start.elapsed() > limit => {
                let _ = child.kill();
                let _ = child.wait();
                panic!("chromium did not finish within {limit:?} on {url}");
            }
            None => std::thread::sleep(Duration::from_millis(50)),
        }
    }
    let out = child.wait_with_output().expect("chromium output");
    let stdout = reader.join().expect("reader thread").expect("chromium stdout");
    assert!(
        out.status.success(),
        "chromium failed on {url}: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&stdout).into_owned()
}

/// The text of the element `<pre id="ID" …>…</pre>` in a dumped DOM, entities decoded.
pub fn pre(dom: &str, id: &str) -> String {
    let open = format!("id=\"{id}\"");
    let at = dom.find(&open).unwrap_or_else(|| panic!("no #{id} in the page"));
    let start = at + dom[at..].find('>').expect("tag end") + 1;
    let end = start + dom[start..].find("</pre>").expect("</pre>");
    dom[start..end].replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&amp;", "&")
}

/// Width, height and RGBA pixels of a PNG.
pub fn decode(path: &Path) -> (u32, u32, Vec<[u8; 4]>) {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::normalize_to_color8() | png::Transformations::ALPHA);
    let mut reader = decoder.read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    let px = buf[..info.buffer_size()].chunks(4).map(|c| [c[0], c[1], c[2], c[3]]).collect();
    (info.width, info.height, px)
}
