//! The two-level settle on the CPU: the kernel's momentum-Jacobi steps (its twin, unchanged) as
//! the smoother, and between every few of them a coarse correction that solves the smooth,
//! soft part of the error at once.
//!
//! Why: a heavy-ball step decays every mode at best by √β a step, and the face's softest
//! modes (the skin sliding over the skull, the inner brow, the lips) by far less, so the
//! momentum must stay high and the stiff modes wait for it. A coarse space that holds the soft
//! modes would let the momentum drop (measured: it does not, see `SettleMethod::TwoLevel`). The space: the surface's vertices gathered into aggregates
//! (a vertex and its ring), each aggregate's epidermis and fascia moving as two rigid
//! translations, smoothed by one damped Jacobi step of the rest stiffness (smoothed
//! aggregation); its Galerkin matrix Φᵀ K Φ of the rest stiffness is factored once per
//! tissue. A correction Φ (ΦᵀKΦ)⁻¹ Φᵀ f is taken only as far as it lowers the energy, since
//! the rest stiffness is not the strained tissue's.
//!
//! On the GPU the same correction is a restriction (each coarse unknown sums the forces on
//! its column's nodes), a dense solve with the factor, and a prolongation (each node adds its
//! columns' weights times the solution): gathers over fixed lists, as the kernel's phase two.

use super::quasi_newton::RestStiffness;
use super::settle::{Lanes, NodeSums, forces_and_energy, project_out_of_skull};
use crate::envelope::NotPositiveDefinite;
use crate::host::SettleUniforms;
use crate::layered::Tissue;
use glam::Vec3;

/// The coarse space and its factored Galerkin matrix.
#[derive(Clone, Debug)]
pub struct CoarseSpace {
    /// Per coarse unknown, its prolongation column: (free coordinate 3·node + axis, weight).
    columns: Vec<Vec<(u32, f32)>>,
    /// The Cholesky factor of Φᵀ K Φ, dense, row-major lower triangle (m × m).
    factor: Vec<f64>,
}

/// Halvings of a coarse correction before it is skipped.
const MAX_HALVINGS: usize = 3;

impl CoarseSpace {
    /// The coarse space of `tissue`'s free nodes.
    pub fn new(tissue: &Tissue) -> Result<Self, NotPositiveDefinite> {
        let n = tissue.surface_count();
        let free = 2 * n;
        let (k, position) = RestStiffness::assemble_rest(tissue);
        let dofs = 3 * free;
        // The rest stiffness in rows of the tissue's own numbering (3·node + axis).
        let mut to_tissue = vec![0u32; dofs];
        for (node, &p) in position.iter().enumerate() {
            for axis in 0..3 {
                to_tissue[3 * p + axis] = (3 * node + axis) as u32;
            }
        }
        let rows = k.rows_sparse(&to_tissue);
        let diagonal: Vec<f64> =
            (0..dofs).map(|r| rows[r].iter().find(|(c, _)| *c as usize == r).map_or(1.0, |(_, v)| *v)).collect();
        let multiply = |x: &[(u32, f64)], out: &mut Vec<f64>, touched: &mut Vec<u32>| {
            for &(j, xj) in x {
                for &(i, a) in &rows[j as usize] {
                    if out[i as usize] == 0.0 {
                        touched.push(i);
                    }
                    out[i as usize] += a * xj;
                }
            }
        };
        // The largest eigenvalue of D⁻¹K, by power iteration, for the smoothing step.
        let mut v: Vec<f64> = (0..dofs).map(|i| 1.0 + (i % 7) as f64 * 0.1).collect();
        let mut lambda = 1.0;
        for _ in 0..30 {
            let x: Vec<(u32, f64)> = v.iter().enumerate().map(|(i, &x)| (i as u32, x)).collect();
            let (mut y, mut touched) = (vec![0.0; dofs], Vec::new());
            multiply(&x, &mut y, &mut touched);
            y.iter_mut().zip(&diagonal).for_each(|(y, d)| *y /= d);
            let norm = y.iter().map(|y| y * y).sum::<f64>().sqrt();
            lambda = norm / v.iter().map(|x| x * x).sum::<f64>().sqrt();
            v = y.iter().map(|y| y / norm).collect();
        }
        let omega = 4.0 / (3.0 * lambda);
        // Aggregates: a vertex with every neighbour still free, then the rest joined to a
        // neighbouring aggregate.
        let mut neighbours = vec![Vec::new(); n];
        for [a, b] in tissue.surface.edges() {
            neighbours[a as usize].push(b as usize);
            neighbours[b as usize].push(a as usize);
        }
        let mut aggregate = vec![usize::MAX; n];
        let mut count = 0;
        for v in 0..n {
            if aggregate[v] == usize::MAX && neighbours[v].iter().all(|&w| aggregate[w] == usize::MAX) {
                aggregate[v] = count;
                for &w in &neighbours[v] {
                    aggregate[w] = count;
                }
                count += 1;
            }
        }
        for v in 0..n {
            if aggregate[v] == usize::MAX {
                aggregate[v] =
                    neighbours[v].iter().map(|&w| aggregate[w]).find(|&a| a != usize::MAX).unwrap_or_else(|| {
                        count += 1;
                        count - 1
                    });
            }
        }
        let mut members = vec![Vec::new(); count];
        for (v, &a) in aggregate.iter().enumerate() {
            members[a].push(v);
        }
        // Tentative columns, smoothed: Φ = (I − ω D⁻¹K) Φ₀.
        let mut columns = Vec::with_capacity(6 * count);
        for vertices in &members {
            for layer in 0..2 {
                for axis in 0..3 {
                    let tentative: Vec<(u32, f64)> =
                        vertices.iter().map(|&v| ((3 * (layer * n + v) + axis) as u32, 1.0)).collect();
                    let (mut y, mut touched) = (vec![0.0; dofs], Vec::new());
                    multiply(&tentative, &mut y, &mut touched);
                    let mut column: std::collections::BTreeMap<u32, f64> = tentative.iter().copied().collect();
                    for &i in &touched {
                        *column.entry(i).or_insert(0.0) -= omega * y[i as usize] / diagonal[i as usize];
                    }
                    columns.push(column.into_iter().filter(|(_, w)| w.abs() > 1e-9).collect::<Vec<_>>());
                }
            }
        }
        // Galerkin matrix Φᵀ K Φ, dense.
        let m = columns.len();
        let mut galerkin = vec![0.0f64; m * m];
        let mut owners: Vec<Vec<usize>> = vec![Vec::new(); dofs];
        for (c, column) in columns.iter().enumerate() {
            for &(i, _) in column {
                owners[i as usize].push(c);
            }
        }
        for (j, column) in columns.iter().enumerate() {
            let (mut y, mut touched) = (vec![0.0; dofs], Vec::new());
            multiply(column, &mut y, &mut touched);
            let mut row = vec![0.0f64; m];
            for &i in &touched {
                for &c in &owners[i as usize] {
                    let w = columns[c].iter().find(|(r, _)| *r == i).map_or(0.0, |(_, w)| *w);
                    row[c] += w * y[i as usize];
                }
            }
            for c in 0..m {
                galerkin[c * m + j] = row[c];
            }
        }
        // Symmetrise the rounding away, then factor.
        for i in 0..m {
            for j in 0..i {
                let mean = 0.5 * (galerkin[i * m + j] + galerkin[j * m + i]);
                galerkin[i * m + j] = mean;
                galerkin[j * m + i] = mean;
            }
        }
        dense_cholesky(&mut galerkin, m)?;
        let columns = columns.into_iter().map(|c| c.into_iter().map(|(i, w)| (i, w as f32)).collect()).collect();
        Ok(Self { columns, factor: galerkin })
    }

    /// Φ (ΦᵀKΦ)⁻¹ Φᵀ f: the displacement of the free nodes (cm) that the coarse space answers
    /// the net forces `forces` (N, per node) with.
    pub fn correction(&self, forces: &[Vec3], out: &mut [Vec3]) {
        let m = self.columns.len();
        let mut c: Vec<f64> = self
            .columns
            .iter()
            .map(|column| column.iter().map(|&(i, w)| w as f64 * forces[i as usize / 3][i as usize % 3] as f64).sum())
            .collect();
        // L y = g, then Lᵀ c = y.
        for i in 0..m {
            let row = &self.factor[i * m..i * m + i];
            let sum: f64 = row.iter().zip(&c[..i]).map(|(l, y)| l * y).sum();
            c[i] = (c[i] - sum) / self.factor[i * m + i];
        }
        for i in (0..m).rev() {
            c[i] /= self.factor[i * m + i];
            let x = c[i];
            for (cj, l) in c[..i].iter_mut().zip(&self.factor[i * m..i * m + i]) {
                *cj -= l * x;
            }
        }
        out.iter_mut().for_each(|o| *o = Vec3::ZERO);
        for (column, &x) in self.columns.iter().zip(&c) {
            for &(i, w) in column {
                out[i as usize / 3][i as usize % 3] += w * x as f32;
            }
        }
    }
}

fn dense_cholesky(a: &mut [f64], m: usize) -> Result<(), NotPositiveDefinite> {
    for i in 0..m {
        for j in 0..=i {
            let mut sum = a[i * m + j];
            for k in 0..j {
                sum -= a[i * m + k] * a[j * m + k];
            }
            if j < i {
                a[i * m + j] = sum / a[j * m + j];
            } else {
                if sum <= 0.0 || !sum.is_finite() {
                    return Err(NotPositiveDefinite { row: i, pivot: sum });
                }
                a[i * m + i] = sum.sqrt();
            }
        }
    }
    Ok(())
}

/// Applies one coarse correction to `displacements` (every node; the skull's are held), as far
/// along it as lowers the energy, or none if no step of it does: returns the force evaluations
/// it took.
#[allow(clippy::too_many_arguments)]
pub fn correct(
    tissue: &Tissue,
    lanes: &Lanes,
    coarse: &CoarseSpace,
    uniforms: &SettleUniforms,
    loads: &[[f32; 4]],
    displacements: &mut [[f32; 4]],
    sums: &mut NodeSums,
    forces: &mut Vec<Vec3>,
) -> u32 {
    let free = 2 * tissue.surface_count();
    forces.resize(tissue.node_count(), Vec3::ZERO);
    let (energy, finite) = forces_and_energy(tissue, lanes, uniforms, loads, displacements, sums, forces);
    if !finite {
        return 1;
    }
    let mut delta = vec![Vec3::ZERO; free];
    coarse.correction(&forces[..free], &mut delta);
    let mut trial = displacements.to_vec();
    let mut step = 1.0f32;
    let mut evaluations = 1;
    for _ in 0..=MAX_HALVINGS {
        trial.copy_from_slice(displacements);
        for (t, d) in trial.iter_mut().zip(&delta) {
            for axis in 0..3 {
                t[axis] += step * d[axis];
            }
        }
        project_out_of_skull(tissue, uniforms, loads, &mut trial);
        let (trial_energy, finite) = forces_and_energy(tissue, lanes, uniforms, loads, &trial, sums, forces);
        evaluations += 1;
        if finite && trial_energy < energy {
            displacements.copy_from_slice(&trial);
            return evaluations;
        }
        step *= 0.5;
    }
    evaluations
}
