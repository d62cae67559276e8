//! The polytope file as it is written on disk: serde structs and nothing else.
//!
//! These types are the JSON schema. They hold what the user wrote, unchecked;
//! [`crate::validate()`] turns them into a [`crate::Polytope`].

use serde::{Deserialize, Serialize};

/// The newest polytope file format version this crate reads and writes.
pub const FORMAT_VERSION: u32 = 1;

/// A polytope file: `P = {x : A x <= b}` (or the convex hull of `vertices`) plus metadata.
///
/// Only `A` and `b` (or `vertices`) are required, so `{"A": [[1, 0], ...], "b": [...]}`
/// pasted from numpy or MATLAB is a valid file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolytopeFile {
    /// File format version; when present it must not be newer than [`FORMAT_VERSION`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub version: Option<u32>,
    /// Short name of the polytope, e.g. `agile_wrist`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Free text for humans.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub notes: Option<String>,
    /// Names of the variables, one per column of `A`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub variables: Option<Vec<String>>,
    /// Unit of every variable, e.g. `deg`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    /// Constraint matrix, one row per inequality.
    #[serde(rename = "A", default, skip_serializing_if = "Option::is_none")]
    pub a: Option<Vec<Vec<f64>>>,
    /// Right-hand side, one entry per row of `A`.
    #[serde(rename = "b", default, skip_serializing_if = "Option::is_none")]
    pub b: Option<Vec<f64>>,
    /// Vertex list; the polytope is their convex hull (alternative to `A`, `b`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vertices: Option<Vec<Vec<f64>>>,
    /// A strictly interior point, e.g. the robot's home configuration. It becomes the
    /// solver's safe point; without it the Chebyshev centre is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interior_point: Option<Vec<f64>>,
    /// Positive diagonal weights `W` of a weighted projection `min (x-y)' W (x-y)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights: Option<Vec<f64>>,
    /// Rows of `A` (indices) whose right-hand side is given at each call of the generated
    /// `project_with`; their `b` entries are the defaults (`Params::DEFAULT`, `qpgen check`).
    /// The other rows are the fixed polytope `P0`, which always holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runtime_rows: Option<Vec<usize>>,
    /// A rate box `|x_k - p_k| <= delta_k` whose centre `p` (and half-widths) are given at
    /// each call of the generated `project_with`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_box: Option<RateBox>,
    /// Free-form record of where the polytope came from (tool, command, data).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<serde_json::Value>,
}

/// A rate box around a point given at each call: `|x_k - p_k| <= delta_k`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateBox {
    /// Default half-widths, one per variable, positive (`Params::DEFAULT`, `qpgen check`).
    pub delta: Vec<f64>,
}
