//! Data association and GOSPA on given inputs, the same code a dwell with origin uncertainty
//! runs (`[association]`): what the cross-checks against other trackers call.

use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use radar_core::ekf::Ekf;
use radar_core::gospa::GospaSolver;
use radar_core::origin::{OriginModel, Rule, SlotAssociation, Workspace};
use radar_core::sensor::Return;
use radar_core::types::{Covariance, Measurement, MeasurementCovariance, Position, State};

use crate::arrays::{Entries, rows, squares};

/// Associates one dwell's returns to a cluster of tracks and updates them: `rule` `"gnn"` or
/// `"jpda"`; tracks `means` (k × 4: m, m/s) and `covariances` (k × 4 × 4); returns
/// `measurements` (m × 2: range m, azimuth rad) with diagonal `noise_variances` (m × 2: m²,
/// rad²). Returns a dict: `means`, `covariances` (posteriors; a coasting track's prior),
/// `took` (k flags), `marginals` (k × (m + 1), JPDA: column 0 no return; empty under GNN)
/// and `assignment` (k, GNN: each track's return or −1; −1s under JPDA).
#[pyfunction]
#[pyo3(signature = (rule, means, covariances, measurements, noise_variances, *, gate_probability, detection_probability, clutter_density, max_joint_events = 4096))]
#[allow(clippy::too_many_arguments)]
pub fn associate<'py>(
    py: Python<'py>,
    rule: &str,
    means: PyReadonlyArray2<'_, f64>,
    covariances: PyReadonlyArray3<'_, f64>,
    measurements: PyReadonlyArray2<'_, f64>,
    noise_variances: PyReadonlyArray2<'_, f64>,
    gate_probability: f64,
    detection_probability: f64,
    clutter_density: f64,
    max_joint_events: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let rule = match rule {
        "gnn" => Rule::Gnn,
        "jpda" => Rule::Jpda,
        other => {
            return Err(PyValueError::new_err(format!(
                "rule must be \"gnn\" or \"jpda\", got {other:?}"
            )));
        }
    };
    let valid = gate_probability > 0.0
        && gate_probability < 1.0
        && (0.0..=1.0).contains(&detection_probability)
        && clutter_density.is_finite()
        && clutter_density > 0.0
        && max_joint_events > 0;
    if !valid {
        return Err(PyValueError::new_err(
            "need 0 < gate_probability < 1, 0 ≤ detection_probability ≤ 1, a finite \
             clutter_density > 0 and max_joint_events ≥ 1",
        ));
    }
    let filters = filters_in(&means, &covariances)?;
    let returns = returns_in(&measurements, &noise_variances)?;
    let model = OriginModel::from_parts(
        rule,
        gate_probability,
        detection_probability,
        clutter_density,
        max_joint_events,
    );
    let mut ws = Workspace::default();
    let mut counts = SlotAssociation::default();
    let posts = model.associate(&filters, &returns, &mut ws, &mut counts);
    let k = filters.len();
    let out_x: Vec<Vec<f64>> = posts
        .iter()
        .zip(&filters)
        .map(|(post, prior)| post.unwrap_or(*prior).x.iter().copied().collect())
        .collect();
    let out_p: Vec<Vec<Vec<f64>>> = posts
        .iter()
        .zip(&filters)
        .map(|(post, prior)| {
            let p = post.unwrap_or(*prior).p;
            (0..4)
                .map(|i| (0..4).map(|j| p[(i, j)]).collect())
                .collect()
        })
        .collect();
    let took: Vec<bool> = posts.iter().map(Option::is_some).collect();
    let cols = returns.len() + 1;
    let beta = ws.marginals();
    let marginals: Vec<Vec<f64>> = beta.chunks(cols).map(<[f64]>::to_vec).collect();
    let assignment: Vec<i64> = (0..k)
        .map(|i| {
            ws.assignment()
                .get(i)
                .copied()
                .flatten()
                .map_or(-1, |j| j as i64)
        })
        .collect();
    let d = PyDict::new(py);
    d.set_item("means", PyArray2::from_vec2(py, &out_x)?)?;
    d.set_item("covariances", PyArray3::from_vec3(py, &out_p)?)?;
    d.set_item("took", PyArray1::from_vec(py, took))?;
    d.set_item(
        "marginals",
        if marginals.is_empty() {
            PyArray2::<f64>::zeros(py, [0, cols], false)
        } else {
            PyArray2::from_vec2(py, &marginals)?
        },
    )?;
    d.set_item("assignment", PyArray1::from_vec(py, assignment))?;
    d.set_item("rejected", counts.rejected)?;
    d.set_item("fallback", counts.fallbacks > 0)?;
    Ok(d)
}

/// The tracks of `means` (k × 4) and `covariances` (k × 4 × 4), checked.
fn filters_in(
    means: &PyReadonlyArray2<'_, f64>,
    covariances: &PyReadonlyArray3<'_, f64>,
) -> PyResult<Vec<Ekf>> {
    let x = rows::<4>(means, "means", Entries::Finite)?;
    let p = squares::<4>(covariances, "covariances", Entries::Finite)?;
    if x.len() != p.len() {
        return Err(PyValueError::new_err(format!(
            "{} means but {} covariances",
            x.len(),
            p.len()
        )));
    }
    Ok(x.iter()
        .zip(&p)
        .map(|(x, p)| Ekf::new(State::from(*x), Covariance::from_fn(|i, j| p[i][j])))
        .collect())
}

/// The returns of `measurements` (m × 2) with diagonal `noise_variances` (m × 2), checked.
fn returns_in(
    measurements: &PyReadonlyArray2<'_, f64>,
    noise_variances: &PyReadonlyArray2<'_, f64>,
) -> PyResult<Vec<Return>> {
    let z = rows::<2>(measurements, "measurements", Entries::Finite)?;
    let r = rows::<2>(noise_variances, "noise_variances", Entries::Positive)?;
    if z.len() != r.len() {
        return Err(PyValueError::new_err(format!(
            "{} measurements but {} noise variances",
            z.len(),
            r.len()
        )));
    }
    Ok(z.iter()
        .zip(&r)
        .map(|(z, r)| Return {
            z: Measurement::from(*z),
            r: MeasurementCovariance::new(r[0], 0.0, 0.0, r[1]),
            target_id: None,
        })
        .collect())
}

/// GOSPA (`p = 2`, `α = 2`, cut-off `cutoff_m`) between track positions `tracks` (n × 2, m)
/// and true positions `truths` (m × 2): a dict of `distance` (m), `localisation`, `missed`
/// and `false` (m², the terms of its square) and `assignment` (n: each track's truth within
/// the cut-off, or −1).
#[pyfunction]
pub fn gospa<'py>(
    py: Python<'py>,
    tracks: PyReadonlyArray2<'_, f64>,
    truths: PyReadonlyArray2<'_, f64>,
    cutoff_m: f64,
) -> PyResult<Bound<'py, PyDict>> {
    if !(cutoff_m.is_finite() && cutoff_m > 0.0) {
        return Err(PyValueError::new_err(format!(
            "cutoff_m must be finite and positive, got {cutoff_m}"
        )));
    }
    let x: Vec<Position> = rows::<2>(&tracks, "tracks", Entries::Finite)?
        .into_iter()
        .map(Position::from)
        .collect();
    let y: Vec<Position> = rows::<2>(&truths, "truths", Entries::Finite)?
        .into_iter()
        .map(Position::from)
        .collect();
    let mut solver = GospaSolver::new();
    let g = solver.compute(&x, &y, cutoff_m);
    let assignment: Vec<i64> = (0..x.len())
        .map(|i| solver.assigned(i).map_or(-1, |j| j as i64))
        .collect();
    let d = PyDict::new(py);
    d.set_item("distance", g.distance)?;
    d.set_item("localisation", g.localisation)?;
    d.set_item("missed", g.missed)?;
    d.set_item("false", g.false_tracks)?;
    d.set_item("assignment", PyArray1::from_vec(py, assignment))?;
    Ok(d)
}
