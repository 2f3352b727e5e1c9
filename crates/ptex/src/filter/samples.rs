//! Filter queries in the fixtures' `*.filter.json` format (fixtures/README.md): the library
//! side of `ptexpack filter FILE.ptx --samples S.json`.

use std::path::Path;
use std::sync::Arc;

use rayon::prelude::*;
use serde_json::Value;

use super::{FilterOptions, FilterType, PtexFilter, TexelCache, DEFAULT_CACHE_BYTES};
use crate::error::PtexError;
use crate::read::{PtexReader, ReadOptions};

/// One parsed sample: options and the `eval` arguments, every number rounded to f32 first
/// (§17.0: the reference's inputs are float32).
#[derive(Debug, Clone, Copy)]
struct Sample {
    opts: FilterOptions,
    face: Option<usize>,
    args: [f32; 8],
    firstchan: Option<usize>,
    nchan: usize,
}

/// Evaluates every entry of the `samples` array of `samples_json` on `ptx` (opened with
/// `premultiply`) and returns the same document with each sample's `result` replaced by ours
/// (NaN as `null`, as the fixtures write it). Samples are evaluated in parallel.
pub fn run_filter_samples(
    ptx: &Path,
    samples_path: &Path,
    samples_json: &[u8],
    premultiply: bool,
) -> Result<Value, PtexError> {
    // Query errors name the query file; texture errors name the texture.
    let bad = |m: String| PtexError::usage(samples_path, m);
    let mut doc: Value =
        serde_json::from_slice(samples_json).map_err(|e| bad(format!("not JSON: {e}")))?;
    let tex = PtexReader::open_with(ptx, ReadOptions { premultiply })?;
    let samples = doc
        .get_mut("samples")
        .and_then(Value::as_array_mut)
        .ok_or_else(|| bad("no \"samples\" array".into()))?;
    let parsed = samples
        .iter()
        .enumerate()
        .map(|(i, s)| parse(s).map_err(|m| bad(format!("sample {i}: {m}"))))
        .collect::<Result<Vec<_>, _>>()?;

    let cache = Arc::new(TexelCache::new(DEFAULT_CACHE_BYTES));
    let results = parsed
        .par_iter()
        .map(|s| {
            let f = PtexFilter::with_cache(&tex, s.opts, cache.clone());
            let mut out = vec![0.0f32; s.nchan];
            let n = match (s.face, s.firstchan) {
                (Some(face), Some(first)) => {
                    let [u, v, uw1, vw1, uw2, vw2, width, blur] = s.args;
                    f.eval(
                        &mut out, first, s.nchan, face, u, v, uw1, vw1, uw2, vw2, width, blur,
                    )?
                }
                // Negative ids or channels: the reference writes nothing.
                _ => 0,
            };
            out.truncate(n);
            Ok(out)
        })
        .collect::<Result<Vec<_>, PtexError>>()?;

    for (s, r) in samples.iter_mut().zip(results) {
        if let Some(obj) = s.as_object_mut() {
            let vals = r
                .into_iter()
                .map(|x| serde_json::Number::from_f64(x as f64).map_or(Value::Null, Value::Number))
                .collect();
            obj.insert("result".into(), Value::Array(vals));
        }
    }
    Ok(doc)
}

fn parse(s: &Value) -> Result<Sample, String> {
    let num = |k: &str| -> Result<f32, String> {
        s.get(k)
            .and_then(Value::as_f64)
            .map(|x| x as f32)
            .ok_or_else(|| format!("missing number \"{k}\""))
    };
    let int = |k: &str| -> Result<i64, String> {
        s.get(k)
            .and_then(Value::as_i64)
            .ok_or_else(|| format!("missing integer \"{k}\""))
    };
    let flag = |k: &str| s.get(k).and_then(Value::as_bool).unwrap_or(false);
    let name = s
        .get("filter")
        .and_then(Value::as_str)
        .ok_or("missing \"filter\"")?;
    // The reference treats an unknown filter type as box.
    let filter = FilterType::from_name(name).unwrap_or(FilterType::Box);
    let sharpness = match s.get("sharpness") {
        None => 0.0,
        Some(_) => num("sharpness")?,
    };
    let nchan = int("nchan")?;
    Ok(Sample {
        opts: FilterOptions {
            filter,
            lerp: flag("lerp"),
            sharpness,
            noedgeblend: flag("noedgeblend"),
        },
        face: usize::try_from(int("face")?).ok(),
        args: [
            num("u")?,
            num("v")?,
            num("uw1")?,
            num("vw1")?,
            num("uw2")?,
            num("vw2")?,
            num("width")?,
            num("blur")?,
        ],
        firstchan: usize::try_from(int("firstchan")?).ok(),
        // Bounded: the output buffer is sized by it.
        nchan: usize::try_from(nchan).unwrap_or(0).min(1 << 16),
    })
}
