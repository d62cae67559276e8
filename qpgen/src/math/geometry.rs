//! Vertex enumeration, volume and convex hulls of small polytopes.

/// Why a convex hull could not be computed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum HullError {
    /// The points do not span the space (the hull has an empty interior).
    Flat,
    /// Too many points for the brute-force hull; the message says which limit.
    TooLarge(String),
}

/// Facets `(a, b)` with `a . x <= b` of the convex hull of `points` (all of one length n >= 1).
///
/// # Errors
/// [`HullError::Flat`] when the points are affinely dependent, [`HullError::TooLarge`] past the size limit.
pub fn hull_from_vertices(points: &[Vec<f64>]) -> Result<Vec<(Vec<f64>, f64)>, HullError> {
    let _ = points;
    Err(HullError::TooLarge("not implemented yet".into()))
}
