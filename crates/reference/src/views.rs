//! The views a scene will be seen from, as one file (VIEWS.json): cameras in the reference
//! renderer's form ([`Camera`], conventions in [`super::conventions`]) with their image sizes.
//! `convert --views` budgets face resolutions from them; `verify` writes the views it renders
//! in this form and renders the views of a given file, so a budget is checked on the cameras
//! it was made for.
//!
//! ```json
//! { "views": [ { "camera": { "position": [0,0,4], "target": [0,0,0], "up": [0,1,0],
//!                            "fov_y_deg": 30, "near": 0.1, "far": 100 },
//!                "width": 256, "height": 256 } ] }
//! ```
//! Every field is required and unknown fields are errors. A view is checked as a scene's camera
//! and size are (finite vectors, a non-zero view direction not parallel to `up`, fov in
//! (0, 180), 0 < near < far, 1 ≤ width, height ≤ [`MAX_IMAGE_SIDE`]); a bad one is a usage
//! error that names the file and the view ("views[1] (camera 1): camera.fov_y_deg: ...").

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::conventions::MAX_IMAGE_SIDE;
use super::error::{ReferenceError, Result};
use super::scene::Camera;

/// Most views one file may hold (each is rasterised once per conversion).
pub const MAX_VIEWS: usize = 4096;
/// Largest VIEWS.json read (a view is ~200 bytes; the cap keeps a hostile file from taking all
/// memory).
pub const MAX_VIEWS_BYTES: u64 = 16 << 20;

/// One view: a camera and the image it renders.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewSpec {
    pub camera: Camera,
    pub width: u32,
    pub height: u32,
}

/// The views of an asset that `verify --views` names: orbit views (indices into
/// [`ASSET_VIEWS`](super::asset::ASSET_VIEWS)), or a VIEWS.json file.
#[derive(Debug, Clone, PartialEq)]
pub enum ViewChoice {
    Orbit(Vec<usize>),
    File(PathBuf),
}

impl ViewChoice {
    /// Every orbit view (what `verify --asset` renders unless told otherwise).
    pub fn all_orbits() -> Self {
        ViewChoice::Orbit((0..super::asset::ASSET_VIEWS.len()).collect())
    }

    /// A comma-separated list of numbers is orbit views, each of which must exist (a usage
    /// error otherwise); anything else names a views file (read with [`Views::read`]).
    pub fn parse(s: &str) -> Result<Self> {
        let numbers = !s.is_empty()
            && s.split(',')
                .all(|v| !v.is_empty() && v.bytes().all(|b| b.is_ascii_digit()));
        if !numbers {
            return Ok(ViewChoice::File(PathBuf::from(s)));
        }
        let last = super::asset::ASSET_VIEWS.len() - 1;
        let mut views = Vec::new();
        for v in s.split(',') {
            match v.parse::<usize>() {
                Ok(n) if n <= last => views.push(n),
                // Too many digits for a number: the list as given.
                Err(_) => {
                    return Err(ReferenceError::Usage(format!(
                        "--views {s}: orbit views are 0-{last}"
                    )))
                }
                Ok(n) => {
                    return Err(ReferenceError::Usage(format!(
                        "--views {n}: orbit views are 0-{last}"
                    )))
                }
            }
        }
        Ok(ViewChoice::Orbit(views))
    }
}

/// VIEWS.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Views {
    pub views: Vec<ViewSpec>,
}

impl Views {
    /// Reads and checks `path`; every error is a usage error naming the file (and the view).
    pub fn read(path: &Path) -> Result<Views> {
        let usage = |m: String| ReferenceError::Usage(format!("{}: {m}", path.display()));
        let meta = std::fs::metadata(path).map_err(|e| usage(e.to_string()))?;
        if meta.is_dir() {
            return Err(usage("is a directory, not a VIEWS.json file".into()));
        }
        if meta.len() > MAX_VIEWS_BYTES {
            return Err(usage(format!(
                "{} bytes, over the limit of {MAX_VIEWS_BYTES} for a views file",
                meta.len()
            )));
        }
        let bytes = std::fs::read(path).map_err(|e| usage(e.to_string()))?;
        Views::parse(&bytes, path)
    }

    /// Parses and checks a views file's bytes; errors name `origin`.
    pub fn parse(bytes: &[u8], origin: &Path) -> Result<Views> {
        let usage = |m: String| ReferenceError::Usage(format!("{}: {m}", origin.display()));
        let de = &mut serde_json::Deserializer::from_slice(bytes);
        let views: Views = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let inner = e.into_inner();
            if inner.is_syntax() || inner.is_eof() {
                // Not JSON at all (a text file, a mesh): say so before the parser's position.
                usage(format!(
                    "not a JSON views file ({inner}); VIEWS.json is {{\"views\": [{{\"camera\": \
                     ..., \"width\": W, \"height\": H}}]}}"
                ))
            } else if field.is_empty() || field == "." {
                usage(inner.to_string())
            } else {
                usage(format!("{field}: {inner}"))
            }
        })?;
        views.validate(origin)?;
        Ok(views)
    }

    /// Checks every view (module comment); the first bad one is the error.
    pub fn validate(&self, origin: &Path) -> Result<()> {
        let usage = |m: String| ReferenceError::Usage(format!("{}: {m}", origin.display()));
        if self.views.is_empty() {
            return Err(usage(
                "views: no views (a budget needs at least one)".into(),
            ));
        }
        if self.views.len() > MAX_VIEWS {
            return Err(usage(format!(
                "views: {} views, over the limit of {MAX_VIEWS}",
                self.views.len()
            )));
        }
        for (i, v) in self.views.iter().enumerate() {
            let at = |m: String| usage(format!("views[{i}] (camera {i}): {m}"));
            for (name, side) in [("width", v.width), ("height", v.height)] {
                if side == 0 || side > MAX_IMAGE_SIDE {
                    return Err(at(format!(
                        "{name}: {side} is outside 1..={MAX_IMAGE_SIDE}"
                    )));
                }
            }
            // The camera's own message names its field; only the view is added here.
            v.camera.validate(Path::new("")).map_err(|e| match e {
                ReferenceError::Scene { msg, .. } => at(msg),
                e => at(e.to_string()),
            })?;
        }
        Ok(())
    }

    /// The file's JSON (pretty, a trailing newline): what `verify` writes, so a user can hand
    /// it back to `convert --views`.
    pub fn to_json(&self) -> String {
        // Plain numbers in a fixed struct order: cannot fail (non-finite floats become null,
        // which `parse` then refuses).
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }
}
