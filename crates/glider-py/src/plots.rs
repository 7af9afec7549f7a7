//! The leaderboard's figures for Python: `render_plots(spec_json)` draws every figure of a
//! plot spec (crates/glider-plots) with the GIL released and returns `[(name, png_bytes)]`.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

/// The PNG of each figure of the plot spec `spec_json`, `[(name, bytes)]` in its order (drawn
/// in parallel, the GIL released). A bad spec raises ValueError naming the figure and field.
#[pyfunction]
pub(crate) fn render_plots(
    py: Python<'_>,
    spec_json: &str,
) -> PyResult<Vec<(String, Py<PyBytes>)>> {
    let pngs = py
        .allow_threads(|| glider_plots::render_json(spec_json))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(pngs
        .into_iter()
        .map(|(name, png)| (name, PyBytes::new(py, &png).unbind()))
        .collect())
}
