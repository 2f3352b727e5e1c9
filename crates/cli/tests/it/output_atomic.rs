//! `convert` replaces OUTDIR whole (output/dir.rs) and skips an OUTDIR that already holds
//! its output, seen from outside: the binary killed mid-run, converted twice, pointed at a
//! directory it did not write.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

use format::manifest::Manifest;
use testkit::Scratch;

fn ptexpack(args: &[&str]) -> Output {
    crate::exe().run(args)
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .expect("read_dir")
        .map(|e| {
            e.expect("dir entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    v.sort();
    v
}

fn example() -> PathBuf {
    testkit::fixtures::workspace_root().join("fixtures/example/cube.ptx")
}

/// Checks that `dir` is a complete output: its manifest reads, every file it lists is there
/// with its listed size, and nothing else is. Returns the runtimes it holds.
fn complete(dir: &Path) -> Result<Vec<String>, String> {
    let m = Manifest::read(dir).map_err(|e| e.to_string())?;
    let mut want = vec!["manifest.json".to_string()];
    for (name, size) in m.listed_files() {
        let md = fs::metadata(dir.join(name)).map_err(|e| format!("{name}: {e}"))?;
        if let Some(s) = size {
            if md.len() != s {
                return Err(format!("{name}: {} bytes, listed {s}", md.len()));
            }
        }
        want.push(name.to_string());
    }
    want.sort();
    let have = names(dir);
    if have != want {
        return Err(format!("files {have:?}, manifest lists {want:?}"));
    }
    Ok(m.settings.runtimes.iter().map(|r| r.to_string()).collect())
}

/// The entries beside OUTDIR other than OUTDIR itself (staging or trash left behind).
fn siblings(out: &Path) -> Vec<String> {
    let parent = out.parent().expect("OUTDIR has a parent");
    let own = out
        .file_name()
        .expect("OUTDIR has a name")
        .to_string_lossy();
    names(parent).into_iter().filter(|n| *n != own).collect()
}

#[test]
fn sigkill_at_any_moment_leaves_the_old_output_or_the_new_one() {
    let s = Scratch::new("output-atomic");
    let input = s.0.join("in");
    fs::create_dir(&input).expect("mkdir");
    let ptx = input.join("big.ptx");
    let ptx_s = ptx.to_str().expect("utf-8 path");
    make_big_input(ptx_s);
    let parent = s.0.join("outs");
    fs::create_dir(&parent).expect("mkdir");
    let out = parent.join("out");
    let out_s = out.to_str().expect("utf-8 path");
    // Two settings, alternated, so that every run has work to do (and a kill between the
    // two would show as a mix of both).
    let runtimes = ["discard,traverse,bordered", "naive,discard-plain"];
    let convert = |i: usize| {
        let mut c = crate::exe().command();
        c.args([
            "convert",
            "--ptex",
            ptx_s,
            "-o",
            out_s,
            "-q",
            "--runtime",
            runtimes[i % 2],
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null());
        c
    };

    // How long a whole run takes here (into a throwaway OUTDIR).
    let t = Instant::now();
    let timing = s.0.join("timing");
    let o = ptexpack(&[
        "convert",
        "--ptex",
        ptx_s,
        "-o",
        timing.to_str().expect("utf-8"),
        "-q",
        "--runtime",
        runtimes[0],
    ]);
    assert!(o.status.success(), "{o:?}");
    let whole = t.elapsed();
    fs::remove_dir_all(&timing).expect("remove the timing output");

    // Kills 0-9 start without OUTDIR; kills 10-19 start with a complete OUTDIR of the other
    // settings, so each must leave that old output or the new one.
    let mut seen = Vec::new();
    for i in 0..20 {
        if i == 10 {
            let o = convert(1).status().expect("run convert");
            assert!(o.success());
            assert_eq!(
                complete(&out).expect("complete"),
                ["discard-plain", "naive"]
            );
        }
        // Spread over the run: from the start (process set-up) to just past its end.
        let delay = whole.mul_f64((i % 10) as f64 / 9.0 * 1.1 + 0.02);
        let settings = if i < 10 { i % 2 } else { 0 };
        let mut child = convert(settings).spawn().expect("spawn convert");
        std::thread::sleep(delay);
        let finished = child.try_wait().expect("try_wait").is_some();
        let _ = child.kill();
        let status = child.wait().expect("wait");
        let state = if out.exists() {
            match complete(&out) {
                Ok(r) => format!("complete {}", r.join(",")),
                Err(e) => panic!("kill {i} after {delay:?}: OUTDIR is not complete: {e}"),
            }
        } else {
            "absent".to_string()
        };
        let how = if finished || status.success() {
            "finished"
        } else {
            "killed"
        };
        eprintln!(
            "kill {i:2} at {:6.1} ms ({how}): OUTDIR {state}; beside it {:?}",
            delay.as_secs_f64() * 1e3,
            siblings(&out)
        );
        seen.push(how);
    }
    assert!(
        seen.iter().filter(|h| **h == "killed").count() >= 5,
        "most runs must be killed before they end: {seen:?} (run of {whole:?})"
    );

    // The next successful run leaves no staging or trash of the killed ones.
    let o = convert(0).status().expect("run convert");
    assert!(o.success());
    complete(&out).expect("complete after a successful run");
    assert_eq!(siblings(&out), Vec::<String>::new());
}

#[test]
fn sigterm_removes_the_staging_directory() {
    let s = Scratch::new("output-atomic");
    let ptx = s.0.join("big.ptx");
    let ptx_s = ptx.to_str().expect("utf-8 path");
    make_big_input(ptx_s);
    let parent = s.0.join("outs");
    let out = parent.join("out");
    let mut child = crate::exe()
        .command()
        .args([
            "convert",
            "--ptex",
            ptx_s,
            "-o",
            out.to_str().expect("utf-8"),
            "-q",
        ])
        .args(["--runtime", "discard,traverse,bordered,naive"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn convert");
    // Wait until the staging directory exists, then terminate the run.
    let t = Instant::now();
    while !parent.is_dir() || siblings(&out).is_empty() {
        assert!(t.elapsed() < Duration::from_secs(30), "no staging appeared");
        std::thread::sleep(Duration::from_millis(2));
    }
    let pid = child.id() as i32;
    // SAFETY: sends SIGTERM to our own child, which has not been waited for (pid not reused).
    assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
    let status = child.wait().expect("wait");
    if status.success() {
        // It finished before the signal arrived: nothing to check but completeness.
        complete(&out).expect("complete");
    } else {
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(status.signal(), Some(libc::SIGTERM), "{status:?}");
        assert!(!out.exists());
    }
    assert_eq!(siblings(&out), Vec::<String>::new());
}

#[test]
fn a_second_convert_with_other_runtimes_leaves_exactly_its_files() {
    let s = Scratch::new("output-atomic");
    let out = s.0.join("out");
    let (ptx, out_s) = (example(), out.to_str().expect("utf-8"));
    let ptx_s = ptx.to_str().expect("utf-8");
    let o = ptexpack(&["convert", "--ptex", ptx_s, "-o", out_s]);
    assert!(o.status.success(), "{o:?}");
    assert_eq!(complete(&out).expect("complete"), ["banded"]);
    let first = names(&out).len();
    let o = ptexpack(&[
        "convert",
        "--ptex",
        ptx_s,
        "-o",
        out_s,
        "--runtime",
        "naive",
    ]);
    assert!(o.status.success(), "{o:?}");
    // complete() also checks that nothing but the manifest's files is there.
    assert_eq!(complete(&out).expect("complete"), ["naive"]);
    assert!(names(&out).len() < first);
    assert!(names(&out).iter().any(|n| n.starts_with("page_")));
    assert!(!names(&out).iter().any(|n| n.starts_with("corner_")));
    assert_eq!(siblings(&out), Vec::<String>::new());
}

#[test]
fn a_foreign_directory_is_refused_with_exit_2_unless_forced() {
    let s = Scratch::new("output-atomic");
    let out = s.0.join("photos");
    fs::create_dir(&out).expect("mkdir");
    fs::write(out.join("holiday.jpg"), b"mine").expect("write");
    let (ptx, out_s) = (example(), out.to_str().expect("utf-8"));
    let ptx_s = ptx.to_str().expect("utf-8");
    let o = ptexpack(&["convert", "--ptex", ptx_s, "-o", out_s]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains(out_s) && err.contains("not written by ptexpack"),
        "{err}"
    );
    assert!(err.contains("--force"), "{err}");
    assert_eq!(names(&out), ["holiday.jpg"]);
    // batch honours it too: OUTROOT/<stem>/ foreign, the asset fails and is left alone.
    let root = s.0.join("root");
    fs::create_dir_all(root.join("cube")).expect("mkdir");
    fs::write(root.join("cube/notes.txt"), b"mine").expect("write");
    let root_s = root.to_str().expect("utf-8");
    let o = ptexpack(&["batch", ptx_s, "-o", root_s]);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("not written by ptexpack"));
    assert_eq!(names(&root.join("cube")), ["notes.txt"]);
    let o = ptexpack(&["batch", ptx_s, "-o", root_s, "--force"]);
    assert!(o.status.success(), "{o:?}");
    complete(&root.join("cube")).expect("complete");

    let o = ptexpack(&["convert", "--ptex", ptx_s, "-o", out_s, "--force"]);
    assert!(o.status.success(), "{o:?}");
    complete(&out).expect("complete");
    assert!(!out.join("holiday.jpg").exists());
    // Now it is ours: no --force needed to convert into it again.
    let o = ptexpack(&[
        "convert",
        "--ptex",
        ptx_s,
        "-o",
        out_s,
        "--runtime",
        "naive",
    ]);
    assert!(o.status.success(), "{o:?}");
}

fn mtime(p: &Path) -> std::time::SystemTime {
    fs::metadata(p).and_then(|m| m.modified()).expect("mtime")
}

#[test]
fn an_identical_convert_is_up_to_date_and_writes_nothing() {
    let s = Scratch::new("output-atomic");
    let ptx = s.0.join("cube.ptx");
    fs::copy(example(), &ptx).expect("copy the example");
    let out = s.0.join("out");
    let (ptx_s, out_s) = (ptx.to_str().expect("utf-8"), out.to_str().expect("utf-8"));
    let args = ["convert", "--ptex", ptx_s, "-o", out_s];
    let o = ptexpack(&args);
    assert!(o.status.success(), "{o:?}");
    let manifest = out.join("manifest.json");
    let first = mtime(&manifest);
    // A coarse file-system clock would hide a rewrite.
    std::thread::sleep(Duration::from_millis(50));

    let o = ptexpack(&args);
    assert!(o.status.success(), "{o:?}");
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        format!("{out_s}: up to date\n")
    );
    assert_eq!(mtime(&manifest), first);

    // Other settings are another output.
    let o = ptexpack(&[&args[..], &["--mip-levels", "2"]].concat());
    assert!(
        !String::from_utf8_lossy(&o.stdout).contains("up to date"),
        "{o:?}"
    );
    let o = ptexpack(&[&args[..], &["--mip-levels", "2"]].concat());
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("up to date"),
        "{o:?}"
    );
    let settled = mtime(&manifest);
    std::thread::sleep(Duration::from_millis(50));

    // --force converts again.
    let o = ptexpack(&[&args[..], &["--mip-levels", "2", "--force"]].concat());
    assert!(
        !String::from_utf8_lossy(&o.stdout).contains("up to date"),
        "{o:?}"
    );
    assert!(mtime(&manifest) > settled);
    let forced = mtime(&manifest);
    std::thread::sleep(Duration::from_millis(50));

    // Touching the input converts again (make compares mtimes).
    let f = fs::File::options().append(true).open(&ptx).expect("open");
    f.set_modified(std::time::SystemTime::now()).expect("touch");
    drop(f);
    let o = ptexpack(&[&args[..], &["--mip-levels", "2"]].concat());
    assert!(
        !String::from_utf8_lossy(&o.stdout).contains("up to date"),
        "{o:?}"
    );
    assert!(mtime(&manifest) > forced);

    // Another input under the same name with an old mtime: the hash tells.
    let old = mtime(&ptx) - Duration::from_secs(3600);
    let bytes = fs::read(&ptx).expect("read");
    let other = s.0.join("other.ptx");
    let o = ptexpack(&[
        "bench",
        "make-input",
        other.to_str().expect("utf-8"),
        "--faces",
        "6",
        "--res",
        "8",
    ]);
    assert!(o.status.success(), "{o:?}");
    fs::rename(&other, &ptx).expect("replace the input");
    assert_ne!(fs::read(&ptx).expect("read"), bytes);
    let f = fs::File::options().append(true).open(&ptx).expect("open");
    f.set_modified(old).expect("set an old mtime");
    drop(f);
    let o = ptexpack(&[&args[..], &["--mip-levels", "2"]].concat());
    assert!(o.status.success(), "{o:?}");
    assert!(
        !String::from_utf8_lossy(&o.stdout).contains("up to date"),
        "{o:?}"
    );
    assert_eq!(Manifest::read(&out).expect("manifest").faces, 6);

    // A listed file gone: converted again.
    let o = ptexpack(&[&args[..], &["--mip-levels", "2"]].concat());
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("up to date"),
        "{o:?}"
    );
    fs::remove_file(out.join("mesh.glb")).expect("remove");
    let o = ptexpack(&[&args[..], &["--mip-levels", "2"]].concat());
    assert!(
        !String::from_utf8_lossy(&o.stdout).contains("up to date"),
        "{o:?}"
    );
    complete(&out).expect("complete");
}

#[test]
fn a_second_batch_converts_nothing() {
    let s = Scratch::new("output-atomic");
    let lib = s.0.join("lib");
    fs::create_dir(&lib).expect("mkdir");
    for name in ["a.ptx", "b.ptx"] {
        fs::copy(example(), lib.join(name)).expect("copy");
    }
    let root = s.0.join("root");
    let (lib_s, root_s) = (lib.to_str().expect("utf-8"), root.to_str().expect("utf-8"));
    let o = ptexpack(&["batch", lib_s, "-o", root_s]);
    assert!(o.status.success(), "{o:?}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("converted 2, failed 0, up to date 0"));
    let o = ptexpack(&["batch", lib_s, "-o", root_s]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{o:?}");
    assert!(out.contains("converted 0, failed 0, up to date 2"), "{out}");
    assert!(
        out.contains(&format!("{}: up to date", root.join("a").display())),
        "{out}"
    );
    let o = ptexpack(&["batch", lib_s, "-o", root_s, "--force"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("converted 2, failed 0, up to date 0"));
}

#[test]
fn an_outdir_holding_an_input_or_the_working_directory_is_refused() {
    let s = Scratch::new("output-atomic");
    let out = s.0.join("out");
    fs::create_dir(&out).expect("mkdir");
    let ptx = out.join("cube.ptx");
    fs::copy(example(), &ptx).expect("copy");
    let (ptx_s, out_s) = (ptx.to_str().expect("utf-8"), out.to_str().expect("utf-8"));
    // Even --force does not delete the input with the old output.
    let o = ptexpack(&["convert", "--ptex", ptx_s, "-o", out_s, "--force"]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(out_s) && err.contains("holds the input"),
        "{err}"
    );
    assert!(ptx.is_file());
    // `-o .` would swap the working directory away from under the shell.
    let o = crate::exe()
        .command()
        .args([
            "convert",
            "--ptex",
            example().to_str().expect("utf-8"),
            "-o",
            ".",
            "--force",
        ])
        .current_dir(s.0.join("out"))
        .output()
        .expect("run ptexpack");
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("holds the current directory"), "{err}");
    assert_eq!(names(&out), ["cube.ptx"]);
}

/// A benchmark input that converts in about a second (2048 faces of 64x64): long enough to be
/// interrupted at many points.
fn make_big_input(ptx: &str) {
    let made = ptexpack(&["bench", "make-input", ptx, "--faces", "2048", "--res", "64"]);
    assert!(made.status.success(), "{made:?}");
}
