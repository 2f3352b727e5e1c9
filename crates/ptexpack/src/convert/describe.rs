//! Describing a converted output (`ptexpack info OUTDIR`): what its manifest says was read,
//! budgeted and written.

use std::fmt::Write as _;
use std::path::Path;

use format::manifest::Manifest;

/// `ptexpack info OUTDIR`: a converted output's inputs, budget settings, classes, memory per
/// runtime and what each budgeting step bought (`dir` names it in the first line).
pub fn manifest_summary(m: &Manifest, dir: &Path) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: ptexpack output ({} {}), {} faces in {} resolution class{}, {} texels",
        dir.display(),
        m.tool.name,
        m.tool.version,
        m.faces,
        m.classes.len(),
        if m.classes.len() == 1 { "" } else { "es" },
        m.texel_format
    );
    for i in &m.inputs {
        let _ = writeln!(s, "  input {:<6} {} (sha256 {})", i.role, i.file, i.sha256);
    }
    let st = &m.settings;
    let opt = |x: Option<String>| x.unwrap_or_else(|| "-".to_string());
    let _ = writeln!(
        s,
        "  budget: max-res {}, texel-density {}, views {}, mip-levels {}",
        opt(st.max_res.map(|x| x.to_string())),
        opt(st.texel_density.map(|x| x.to_string())),
        match (
            m.input(format::InputRole::Views),
            st.texels_per_pixel,
            st.anisotropy
        ) {
            (Some(v), Some(k), Some(a)) =>
                format!("{} ({k} texels per pixel, anisotropy {a})", v.file),
            _ => "-".to_string(),
        },
        opt(st.mip_levels.map(|x| x.to_string()))
    );
    for mem in &m.memory {
        let _ = writeln!(
            s,
            "  {:<16} {:>10.3} MB texels, {} B tables",
            mem.runtime,
            mem.texel_bytes as f64 / 1e6,
            mem.table_bytes
        );
    }
    for sv in &m.savings {
        let ratio = if sv.bytes_before > 0 {
            format!(
                " ({:.1}% of before)",
                100.0 * sv.bytes_after as f64 / sv.bytes_before as f64
            )
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "  saving: {}: {} face{} capped, {} B -> {} B{ratio}",
            sv.what,
            sv.faces_changed,
            if sv.faces_changed == 1 { "" } else { "s" },
            sv.bytes_before,
            sv.bytes_after
        );
    }
    s
}
