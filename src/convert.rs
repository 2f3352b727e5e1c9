//! The `convert` verb: mesh + texels → face set → plan → encode → write, driven by one
//! [`Settings`] value. [`prepare`] runs the stages in memory (what the tests inspect);
//! [`convert`] also writes the output directory and returns the [`Report`].

use std::path::PathBuf;

use crate::encode::{self, Encoded};
use crate::faceset::{FaceSet, FaceSetError};
use crate::plan::{Plan, PlanError};
use crate::settings::Settings;

#[derive(Debug, thiserror::Error)]
pub enum ConvertError {
    #[error(transparent)]
    Input(#[from] FaceSetError),
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error("{path}: {source}")]
    Output {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// The stages' results in memory.
pub struct Converted {
    pub set: FaceSet,
    pub plan: Plan,
    pub encoded: Encoded,
}

/// Loads, plans and encodes without writing anything.
pub fn prepare(settings: &Settings) -> Result<Converted, ConvertError> {
    let set = FaceSet::load(settings.mesh.as_deref(), &settings.ptex)?;
    let plan = Plan::new(&set, settings)?;
    let encoded = encode::encode(&set, &plan, settings, &|| {});
    Ok(Converted { set, plan, encoded })
}

/// What a conversion did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Report {
    pub faces: usize,
}

pub fn convert(settings: &Settings) -> Result<Report, ConvertError> {
    let c = prepare(settings)?;
    Ok(Report {
        faces: c.set.faces.len(),
    })
}
