//! What build systems read from ptexpack: Make/Ninja depfiles for `convert --depfile` and the
//! ninja file of `batch --emit-ninja`, whose commands carry the batch's options as `convert`
//! flags again ([`convert_args`]).

use std::path::Path;

use crate::settings::{
    BcQuality, Compression, Settings, DEFAULT_ATLAS_PADDING, DEFAULT_BC_AGREE_PASSES,
    DEFAULT_MEMORY,
};

/// The `convert` flags that give `settings`' conversion options again (not its paths, nor a
/// view budget, which `batch` has not), for the command a build file runs. `--runtime`,
/// `--format`, `--float`, `--color-space` and `--quiet` are always written; the others where set, and
/// the newer ones (`--memory`, `--atlas-padding`, the compression flags) only where not
/// their defaults, so the commands of existing build files stay as they were.
pub fn convert_args(settings: &Settings) -> Vec<String> {
    let names: Vec<&str> = settings.runtimes.iter().map(|r| r.name()).collect();
    let mut v = vec!["--runtime".to_string(), names.join(",")];
    let mut opt = |flag: &str, value: Option<String>| {
        if let Some(x) = value {
            v.push(flag.to_string());
            v.push(x);
        }
    };
    opt("--max-res", settings.max_res.map(|x| x.to_string()));
    opt(
        "--texel-density",
        settings.texel_density.map(|x| x.to_string()),
    );
    opt("--mip-levels", settings.mip_levels.map(|x| x.to_string()));
    opt("--format", Some(settings.format.to_string()));
    opt("--float", Some(settings.float_format.to_string()));
    opt("--color-space", Some(settings.color_space.to_string()));
    opt("--zstd", settings.zstd.map(|x| x.to_string()));
    opt(
        "--memory",
        (settings.memory != DEFAULT_MEMORY).then(|| (settings.memory >> 20).to_string()),
    );
    opt(
        "--atlas-padding",
        (settings.atlas_padding != DEFAULT_ATLAS_PADDING)
            .then(|| settings.atlas_padding.to_string()),
    );
    opt(
        "--compress",
        (settings.compress != Compression::None).then(|| settings.compress.to_string()),
    );
    opt(
        "--bc-quality",
        (settings.bc_quality != BcQuality::default()).then(|| settings.bc_quality.to_string()),
    );
    opt(
        "--layout",
        (settings.layout != format::Layout::Classes).then(|| settings.layout.to_string()),
    );
    opt(
        "--bc-agree-passes",
        (settings.bc_agree_passes != DEFAULT_BC_AGREE_PASSES)
            .then(|| settings.bc_agree_passes.to_string()),
    );
    // A build step prints nothing on success (ninja prints its own line per edge).
    v.push("--quiet".to_string());
    if settings.force {
        v.push("--force".to_string());
    }
    v
}

/// One path as a Make (and Ninja) depfile spells it. Make splits on spaces, expands `$` and
/// reads `#` as a comment, so those are escaped; ninja's depfile parser reads the same forms.
pub fn make_escape(p: &Path) -> String {
    let s = p.to_string_lossy();
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            ' ' => out.push_str("\\ "),
            '$' => out.push_str("$$"),
            '#' => out.push_str("\\#"),
            c => out.push(c),
        }
    }
    out
}

/// A depfile: `target: prerequisites`, one prerequisite per continued line so a diff of two
/// depfiles reads line by line.
pub fn depfile(target: &Path, prerequisites: &[&Path]) -> String {
    let mut s = format!("{}:", make_escape(target));
    for p in prerequisites {
        s.push_str(" \\\n  ");
        s.push_str(&make_escape(p));
    }
    s.push('\n');
    s
}

/// A path in a ninja build line: `$`, space and `:` are ninja syntax there.
pub fn ninja_path(p: &Path) -> String {
    let s = p.to_string_lossy();
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '$' => out.push_str("$$"),
            ' ' => out.push_str("$ "),
            ':' => out.push_str("$:"),
            c => out.push(c),
        }
    }
    out
}

/// A word for `/bin/sh`, quoted only when it needs to be (so the common case stays readable
/// in `ninja -v`).
pub fn shell_quote(s: &str) -> String {
    let plain = !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-_./,=+@%".contains(&b));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// A value in a ninja variable binding: only `$` is special there (the shell quoting is
/// the caller's).
pub fn ninja_value(s: &str) -> String {
    s.replace('$', "$$")
}

/// One asset of an emitted ninja file.
pub struct NinjaEdge<'a> {
    pub mesh: Option<&'a Path>,
    pub ptex: &'a Path,
    pub out_dir: &'a Path,
}

impl<'a> From<&'a crate::batch::Asset> for NinjaEdge<'a> {
    fn from(a: &'a crate::batch::Asset) -> Self {
        Self {
            mesh: a.mesh.as_deref(),
            ptex: &a.ptex,
            out_dir: &a.out_dir,
        }
    }
}

/// A ninja file converting each edge's asset with `exe convert ... <flags>`. The target is
/// OUTDIR/manifest.json (written last, and left alone by an up-to-date run, hence `restat`);
/// convert's depfile names every file it read, so ninja learns the inputs from the run itself.
pub fn ninja_file(exe: &Path, flags: &[String], edges: &[NinjaEdge]) -> String {
    // The user's words are escaped; the variable references are ninja's.
    let mut cmd = ninja_value(&shell_quote(&exe.to_string_lossy()));
    cmd.push_str(" convert $mesh --ptex $in -o $outdir --depfile $out.d");
    for f in flags {
        cmd.push(' ');
        cmd.push_str(&ninja_value(&shell_quote(f)));
    }
    let mut s = String::from("# Written by `ptexpack batch --emit-ninja`; run ninja in the directory batch ran in\n# (the paths are as batch was given them).\n");
    s.push_str("ninja_required_version = 1.3\n\n");
    s.push_str("rule ptexpack\n");
    s.push_str(&format!("  command = {cmd}\n"));
    s.push_str("  description = ptexpack $outdir\n");
    s.push_str("  depfile = $out.d\n  deps = gcc\n  restat = 1\n");
    for e in edges {
        let target = e.out_dir.join(format::manifest::MANIFEST_FILE);
        s.push_str(&format!(
            "\nbuild {}: ptexpack {}",
            ninja_path(&target),
            ninja_path(e.ptex)
        ));
        if let Some(m) = e.mesh {
            s.push_str(&format!(" | {}", ninja_path(m)));
        }
        s.push('\n');
        let mesh = e
            .mesh
            .map(|m| shell_quote(&m.to_string_lossy()))
            .unwrap_or_default();
        s.push_str(&format!("  mesh = {}\n", ninja_value(&mesh)));
        s.push_str(&format!(
            "  outdir = {}\n",
            ninja_value(&shell_quote(&e.out_dir.to_string_lossy()))
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depfile_escapes_make_syntax() {
        let d = depfile(
            Path::new("out/a b/manifest.json"),
            &[Path::new("in/$x#1.ptx"), Path::new("m.obj")],
        );
        assert_eq!(
            d,
            "out/a\\ b/manifest.json: \\\n  in/$$x\\#1.ptx \\\n  m.obj\n"
        );
    }

    #[test]
    fn ninja_paths_and_words() {
        assert_eq!(ninja_path(Path::new("a b:$c")), "a$ b$:$$c");
        assert_eq!(shell_quote("out/a"), "out/a");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
    }
}
