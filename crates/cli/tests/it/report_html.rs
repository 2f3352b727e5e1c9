//! `ptexpack verify`'s REPORTDIR/index.html opened in headless Chromium, with the charts and
//! the budget sweep it shows: every `<img>` (the PNG renders and heatmaps, the SVG charts)
//! loads with a non-zero natural size, the page logs nothing to the console and raises no
//! error, its runs table has a row per run of report.json, its links are relative, and strings
//! from the scene (a hostile scene name) are escaped. A copy of the page with a broken image
//! and a console error shows that the check catches both.
//!
//! The check is a small script injected into a copy of the page only (the report itself has
//! no script): on `load` it writes what it saw into the DOM, which `--dump-dom` prints.
//!
//! Needs a GPU adapter (lavapipe in CI) and /usr/bin/chromium (Debian's `chromium`, installed by
//! .ci/run; `PTEXPACK_CHROMIUM` names another). Without either the test says so in one line
//! and passes, except under `CI=true`, where it fails.
#![cfg(feature = "verify")]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use reference::Scene;
use testkit::Scratch;
use verify::Gpu;

fn ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true")
}

fn skip(why: String) {
    if ci() {
        panic!("CI=true and {why}");
    }
    eprintln!("skipped: {why}");
}

fn chromium() -> Option<PathBuf> {
    let p = std::env::var_os("PTEXPACK_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    if p.is_file() {
        Some(p)
    } else {
        skip(format!(
            "no Chromium at {} (Debian package chromium)",
            p.display()
        ));
        None
    }
}

/// Injected at the top of `<head>` of the test's copy: records load and script errors and
/// console.error calls; on load, every image's natural size and the runs table's row count.
const CHECK: &str = r#"<script>
window.__errors = [];
addEventListener('error', function (e) {
  var t = e.target;
  __errors.push(t && t !== window ? 'failed to load ' + (t.src || t.href || t.tagName) : String(e.message));
}, true);
var __ce = console.error;
console.error = function () { __errors.push(Array.prototype.join.call(arguments, ' ')); __ce.apply(console, arguments); };
addEventListener('unhandledrejection', function (e) { __errors.push('rejection ' + e.reason); });
addEventListener('load', function () {
  var imgs = Array.prototype.map.call(document.images, function (i) {
    return { src: i.getAttribute('src'), complete: i.complete, w: i.naturalWidth, h: i.naturalHeight };
  });
  var svgs = Array.prototype.map.call(document.querySelectorAll('svg'), function (s) {
    var r = s.getBoundingClientRect(); return { w: r.width, h: r.height };
  });
  var rows = document.querySelectorAll('#runs tbody tr').length;
  var verdicts = document.querySelectorAll('#verdicts tbody tr').length;
  var untitled = Array.prototype.filter.call(
    document.querySelectorAll('#verdicts thead th, #runs thead th'),
    function (th) { return !th.title; }).map(function (th) { return th.textContent; });
  var pre = document.createElement('pre');
  pre.id = 'ptexpack-check';
  pre.textContent = JSON.stringify({ imgs: imgs, svgs: svgs, rows: rows, verdicts: verdicts,
    untitled: untitled, errors: __errors });
  document.body.appendChild(pre);
});
</script>
"#;

struct Seen {
    check: serde_json::Value,
    /// Console lines Chromium logged (`:CONSOLE` in its stderr log).
    console: Vec<String>,
}

/// Opens `page` in headless Chromium and returns what the injected script recorded.
fn open(chromium: &Path, page: &Path, profile: &Path) -> Seen {
    let mut child = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--enable-logging=stderr",
            "--v=0",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("file://{}", page.display()))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("chromium starts");
    // Drain both pipes on threads so that a chatty log cannot block the browser.
    let mut out = child.stdout.take().expect("stdout");
    let mut err = child.stderr.take().expect("stderr");
    let o = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut out, &mut s).ok();
        s
    });
    let e = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut err, &mut s).ok();
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within 120 s on {}", page.display());
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let (dom, log) = (o.join().expect("stdout"), e.join().expect("stderr"));
    assert!(status.success(), "chromium: {status}\n{log}");
    let open = "<pre id=\"ptexpack-check\">";
    let at = dom
        .find(open)
        .unwrap_or_else(|| panic!("the check did not run on {}:\n{dom}\n{log}", page.display()));
    let rest = &dom[at + open.len()..];
    let text = &rest[..rest.find("</pre>").expect("</pre>")];
    let json = text
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&");
    Seen {
        check: serde_json::from_str(&json).unwrap_or_else(|e| panic!("{e}: {json}")),
        console: log
            .lines()
            .filter(|l| l.contains(":CONSOLE"))
            .map(str::to_string)
            .collect(),
    }
}

/// The test's copy of `html` with the check injected.
fn instrumented(html: &str) -> String {
    let at = html.find("<head>").expect("<head>") + "<head>".len();
    format!("{}\n{CHECK}{}", &html[..at], &html[at..])
}

/// Every `src="..."` and `href="..."` value of `html`.
fn links(html: &str) -> Vec<String> {
    let mut v = Vec::new();
    for attr in ["src=\"", "href=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let end = rest.find('"').expect("closing quote");
            v.push(rest[..end].to_string());
            rest = &rest[end..];
        }
    }
    v
}

#[test]
fn index_html_loads_in_headless_chromium() {
    if let Err(e) = Gpu::new() {
        return skip(format!("no GPU adapter ({e})"));
    }
    let Some(chromium) = chromium() else { return };
    let dir = Scratch::new("html-page");
    // A scene whose name is markup: the page must show it as text.
    let name = "<b>plane</b> & \"co\"";
    let safe = verify::file_safe(name);
    let mut scene = Scene::preset("plane").expect("preset");
    scene.name = name.to_string();
    let scene_file = dir.0.join("scene.json");
    std::fs::write(&scene_file, scene.to_json()).expect("scene");
    let report = dir.0.join("report");
    let out = crate::exe()
        .command()
        .env("NODEVICE_SELECT", "1")
        .args(["verify", "--scene"])
        .arg(&scene_file)
        .args(["--size", "64x64", "--spp", "2", "--frames", "2"])
        .args(["--time-size", "64x64", "--msaa", "1,4"])
        .args([
            "--runtime",
            "discard,traverse",
            "--sweep-max-res",
            "8,4096",
            "-o",
        ])
        .arg(&report)
        .output()
        .expect("verify runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("report.json")).expect("report.json"))
            .expect("JSON");
    let runs = json["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 2 * 2, "two runtimes at two rates");
    // The command and the settings are recorded; a verdict per scene and rate.
    let inv = &json["invocation"];
    assert!(
        inv["command"]
            .as_str()
            .is_some_and(|c| c.contains("verify") && c.contains("--spp 2")),
        "{inv}"
    );
    assert_eq!(
        (inv["spp"].as_u64(), inv["frames"].as_u64()),
        (Some(2), Some(2)),
        "{inv}"
    );
    assert_eq!(inv["time_size"], serde_json::json!([64, 64]), "{inv}");
    let verdicts = json["verdicts"].as_array().expect("verdicts");
    assert_eq!(verdicts.len(), 2, "{verdicts:?}");
    for v in verdicts {
        let names = ["discard", "traverse"];
        assert!(
            names.contains(&v["recommended"]["runtime"].as_str().unwrap_or("")),
            "{v}"
        );
        assert!(v["recommended"]["mean"].as_f64().is_some(), "{v}");
    }

    // The sweep: a point per max-res, runtime and rate. At 4096 (above every face's
    // resolution) the conversion is the main one, so bytes and errors are the main run's; at 8
    // it is smaller, and its bytes are what that conversion's manifest says.
    let sweep = json["sweep"].as_array().expect("sweep");
    assert_eq!(sweep.len(), 2 * runs.len(), "{sweep:?}");
    let manifest8: serde_json::Value = serde_json::from_slice(
        &std::fs::read(report.join(format!("assets/{safe}/sweep/max-res-8/manifest.json")))
            .expect("the max-res 8 conversion"),
    )
    .expect("manifest");
    for r in runs.iter().filter(|r| r["status"] == "ok") {
        let at = |n: u64| {
            sweep
                .iter()
                .find(|p| {
                    p["max_res"] == n && p["runtime"] == r["runtime"] && p["msaa"] == r["msaa"]
                })
                .unwrap_or_else(|| panic!("no sweep point {n} for {r}"))
        };
        let full = at(4096);
        assert_eq!(full["gpu_bytes"], r["gpu_bytes"], "{full} {r}");
        assert_eq!(full["p999"], r["p999"], "{full} {r}");
        assert_eq!(full["mean"], r["mean"], "{full} {r}");
        let small = at(8);
        let m = manifest8["memory"]
            .as_array()
            .expect("memory")
            .iter()
            .find(|m| m["runtime"] == r["runtime"])
            .expect("the runtime's memory");
        let bytes = m["texel_bytes"].as_u64().expect("n") + m["table_bytes"].as_u64().expect("n");
        assert_eq!(small["gpu_bytes"].as_u64(), Some(bytes), "{small}");
        assert!(bytes < r["gpu_bytes"].as_u64().expect("n"), "{small} {r}");
    }
    // The memory split: parts sum to the total, which is what the runtime put on the GPU.
    for m in json["memory"].as_array().expect("memory") {
        let part = |k: &str| m[k].as_u64().expect("bytes");
        let sum = part("face_bytes")
            + part("border_padding_bytes")
            + part("mip_bytes")
            + part("coverage_bytes")
            + part("table_bytes");
        assert_eq!(sum, part("total_bytes"), "{m}");
        let run = runs
            .iter()
            .find(|r| r["runtime"] == m["runtime"] && r["status"] == "ok")
            .expect("a run");
        assert_eq!(run["gpu_bytes"].as_u64(), Some(sum), "{m} {run}");
    }

    let html = std::fs::read_to_string(report.join("index.html")).expect("index.html");
    assert!(!html.contains(name), "the scene name is not escaped");
    assert!(html.contains("&lt;b&gt;plane&lt;/b&gt; &amp; &quot;co&quot;"));
    for l in links(&html) {
        assert!(
            !l.contains("://") && !l.starts_with('/') && !l.starts_with("data:"),
            "not a relative link: {l}"
        );
        let file = l.split('#').next().unwrap_or("");
        assert!(
            file.is_empty() || report.join(file).is_file(),
            "{l} missing"
        );
    }
    let charts: Vec<String> = ["time", "msaa", "memory", "sweep"]
        .iter()
        .map(|k| format!("charts/{safe}_{k}.svg"))
        .collect();
    for c in &charts {
        let svg = std::fs::read_to_string(report.join(c)).expect("a chart");
        assert!(svg.starts_with("<svg") && svg.contains("width=\""), "{c}");
        // The legend names the runtimes; the title is the escaped scene name.
        assert!(
            svg.contains("\ndiscard") && svg.contains("\ntraverse"),
            "{c}"
        );
        assert!(svg.contains("&lt;b&gt;plane") && !svg.contains(name), "{c}");
    }

    let page = report.join("check.html");
    std::fs::write(&page, instrumented(&html)).expect("write");
    let seen = open(&chromium, &page, &dir.0.join("profile"));
    let imgs = seen.check["imgs"].as_array().expect("imgs");
    // The four charts, the reference in each runtime row, a render and a heatmap per run.
    assert_eq!(imgs.len(), charts.len() + 2 + 2 * runs.len(), "{imgs:?}");
    for i in imgs {
        assert!(
            i["complete"] == true && i["w"].as_u64() > Some(0) && i["h"].as_u64() > Some(0),
            "an image did not load: {i}"
        );
    }
    for c in &charts {
        assert!(
            imgs.iter().any(|i| i["src"] == c.as_str()),
            "{c} is not on the page"
        );
    }
    for s in seen.check["svgs"].as_array().expect("svgs") {
        assert!(
            s["w"].as_f64() > Some(0.0) && s["h"].as_f64() > Some(0.0),
            "{s}"
        );
    }
    assert_eq!(seen.check["errors"], serde_json::json!([]), "page errors");
    assert!(seen.console.is_empty(), "console: {:?}", seen.console);
    assert_eq!(seen.check["rows"].as_u64(), Some(runs.len() as u64));
    // Which runtime to use: a verdict row per scene and rate, every header explained.
    assert_eq!(
        seen.check["verdicts"].as_u64(),
        Some(2),
        "one scene at 1x and 4x"
    );
    assert_eq!(
        seen.check["untitled"],
        serde_json::json!([]),
        "headers without a title"
    );

    // The control: one image broken and a console error; the check must see both.
    let broken = instrumented(&html)
        .replacen(&charts[0], "charts/missing.svg", 1)
        .replacen(
            "</body>",
            "<script>console.error('control')</script></body>",
            1,
        );
    let page = report.join("broken.html");
    std::fs::write(&page, broken).expect("write");
    let seen = open(&chromium, &page, &dir.0.join("profile2"));
    let imgs = seen.check["imgs"].as_array().expect("imgs");
    assert!(imgs
        .iter()
        .any(|i| i["src"] == "charts/missing.svg" && i["w"] == 0));
    let errors = seen.check["errors"].to_string();
    assert!(
        errors.contains("missing.svg") && errors.contains("control"),
        "{errors}"
    );
    assert!(
        seen.console.iter().any(|l| l.contains("control")),
        "{:?}",
        seen.console
    );
}

#[test]
fn sweep_usage_errors_exit_2_before_any_work() {
    let dir = Scratch::new("html-usage");
    // An output directory and a .ptx that pass the --asset checks, so that the sweep's is the
    // one that fails.
    std::fs::write(dir.0.join("manifest.json"), "{}").expect("write");
    let ptx = dir.0.join("a.ptx");
    std::fs::write(&ptx, b"x").expect("write");
    // Beside the asset, not inside it (a report inside an input is refused first).
    let reports = Scratch::new("html-usage-report");
    let report = reports.0.join("report");
    let cases: [(Vec<std::ffi::OsString>, &str); 3] = [
        (
            vec!["--sweep-max-res".into(), "8,12".into()],
            "12 is not a power of two",
        ),
        (
            vec!["--sweep-max-res".into(), "0".into()],
            "0 is not a power of two",
        ),
        (
            vec![
                "--sweep-max-res".into(),
                "8".into(),
                "--asset".into(),
                dir.0.clone().into(),
                "--ptex".into(),
                ptx.clone().into(),
            ],
            "--sweep-max-res",
        ),
    ];
    for (args, says) in cases {
        let out = crate::exe()
            .command()
            .env("NODEVICE_SELECT", "1")
            .arg("verify")
            .args(&args)
            .arg("-o")
            .arg(&report)
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: one line: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!report.exists(), "{args:?} wrote the report directory");
    }
}

/// `verify --compress bc7`: report.json pairs every BC7 run with its uncompressed 8-bit
/// baseline (the runs of `plane+u8` and `plane+bc7`, read back independently), the BC7 runs
/// use at least 2.5x fewer GPU bytes, and the page shows the compression table and chart,
/// which loads in Chromium.
#[test]
fn compression_report_pairs_each_compressed_run_with_its_8_bit_baseline() {
    if let Err(e) = Gpu::new() {
        return skip(format!("no GPU adapter ({e})"));
    }
    let dir = Scratch::new("html-compress");
    let report = dir.0.join("report");
    let out = crate::exe()
        .command()
        .env("NODEVICE_SELECT", "1")
        .args(["verify", "--scene", "plane", "--runtime", "discard,atlas"])
        .args(["--size", "48x48", "--spp", "2", "--frames", "2"])
        .args([
            "--time-size",
            "32x32",
            "--msaa",
            "4",
            "--compress",
            "bc7",
            "-o",
        ])
        .arg(&report)
        .output()
        .expect("verify runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("report.json")).expect("report.json"))
            .expect("JSON");
    let runs = json["runs"].as_array().expect("runs");
    let run = |scene: &str, rt: &str| {
        runs.iter()
            .find(|r| r["scene"] == scene && r["runtime"] == rt && r["msaa"] == 4)
            .unwrap_or_else(|| panic!("no {scene} {rt} run"))
    };
    let points = json["compression"].as_array().expect("compression");
    assert_eq!(points.len(), 2, "{points:?}");
    for rt in ["discard", "atlas"] {
        let p = points
            .iter()
            .find(|p| p["runtime"] == rt)
            .unwrap_or_else(|| panic!("no {rt} point"));
        assert_eq!(
            (&p["scene"], &p["mode"], &p["msaa"]),
            (&"plane".into(), &"bc7".into(), &4.into())
        );
        let (u8r, bc) = (run("plane+u8", rt), run("plane+bc7", rt));
        assert_eq!(u8r["status"], "ok");
        assert_eq!(bc["status"], "ok", "{bc}");
        for (k, r) in [("", bc), ("_base", u8r)] {
            assert_eq!(p[format!("gpu_bytes{k}")], r["gpu_bytes"], "{p}");
            assert_eq!(p[format!("seam_excess{k}")], r["seam_excess"], "{p}");
            assert_eq!(p[format!("mean{k}")], r["mean"], "{p}");
            assert_eq!(p[format!("time_ms{k}")], r["time_ms"], "{p}");
        }
        let (a, b) = (
            p["gpu_bytes_base"].as_u64().expect("bytes"),
            p["gpu_bytes"].as_u64().expect("bytes"),
        );
        assert!(a as f64 >= 2.5 * b as f64, "{rt}: {a} vs {b} bytes");
        assert!(
            stdout.contains("plane+bc7 against plane+u8 at 4x")
                && stdout.contains(&format!(" {rt} ")),
            "{stdout}"
        );
    }
    let html = std::fs::read_to_string(report.join("index.html")).expect("index.html");
    assert_eq!(
        html.matches("<tr><td>plane</td><td>bc7</td><td>plane+u8</td>")
            .count(),
        2,
        "the compression table"
    );
    let chart = "charts/plane_compress.svg";
    let svg = std::fs::read_to_string(report.join(chart)).expect("the compression chart");
    for text in [
        "bc7 bytes",
        "u8 bytes",
        "as baked bytes",
        "\ndiscard",
        "\natlas",
        "seam excess",
    ] {
        assert!(svg.contains(text), "{chart} lacks {text:?}");
    }
    assert!(html.contains(chart), "the chart is not on the page");
    let Some(chromium) = chromium() else { return };
    let page = report.join("check.html");
    std::fs::write(&page, instrumented(&html)).expect("write");
    let seen = open(&chromium, &page, &dir.0.join("profile"));
    let imgs = seen.check["imgs"].as_array().expect("imgs");
    let c = imgs
        .iter()
        .find(|i| i["src"] == chart)
        .expect("the chart's <img>");
    assert!(c["complete"] == true && c["w"].as_u64() > Some(0), "{c}");
    assert_eq!(seen.check["errors"], serde_json::json!([]), "page errors");
}
