//! A sparse symmetric positive definite matrix stored by its envelope (each row from its first
//! non-zero to the diagonal), its Cholesky factor in place, and the reverse Cuthill–McKee
//! ordering that keeps the envelope narrow. The quasi-Newton settle factors the tissue's rest
//! stiffness with it once per tissue and solves with the factor at every step.

/// A graph's vertices renumbered by reverse Cuthill–McKee: `order[new] = old`. Each connected
/// component starts from a vertex of least degree.
pub fn reverse_cuthill_mckee(neighbours: &[Vec<usize>]) -> Vec<usize> {
    let n = neighbours.len();
    let mut by_degree: Vec<usize> = (0..n).collect();
    by_degree.sort_by_key(|&v| (neighbours[v].len(), v));
    let mut placed = vec![false; n];
    let mut order = Vec::with_capacity(n);
    for &start in &by_degree {
        if placed[start] {
            continue;
        }
        placed[start] = true;
        let mut head = order.len();
        order.push(start);
        while head < order.len() {
            let v = order[head];
            head += 1;
            let mut next: Vec<usize> = neighbours[v].iter().copied().filter(|&w| !placed[w]).collect();
            next.sort_by_key(|&w| (neighbours[w].len(), w));
            next.dedup();
            for w in next {
                placed[w] = true;
                order.push(w);
            }
        }
    }
    order.reverse();
    order
}

/// The lower triangle of a symmetric matrix, row by row from each row's first stored column to
/// the diagonal; after [`Envelope::factor`], its Cholesky factor L (A = L Lᵀ) in the same place.
#[derive(Clone, Debug)]
pub struct Envelope {
    /// Per row its first stored column.
    first: Vec<usize>,
    /// Where each row starts in `values`; row i holds columns first[i]..=i.
    start: Vec<usize>,
    values: Vec<f64>,
}

/// A matrix that is not positive definite: the pivot of `row` was not positive.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("the matrix is not positive definite: pivot {pivot:e} at row {row}")]
pub struct NotPositiveDefinite {
    /// The row.
    pub row: usize,
    /// Its pivot.
    pub pivot: f64,
}

impl Envelope {
    /// A zero matrix whose row i stores columns `first[i]..=i`.
    pub fn zeros(first: Vec<usize>) -> Self {
        let mut start = Vec::with_capacity(first.len() + 1);
        let mut total = 0;
        for (i, &f) in first.iter().enumerate() {
            assert!(f <= i, "row {i} starts after its diagonal");
            start.push(total);
            total += i - f + 1;
        }
        start.push(total);
        Self { first, start, values: vec![0.0; total] }
    }

    /// Rows (and columns).
    pub fn size(&self) -> usize {
        self.first.len()
    }

    /// Adds `value` to entry (row, column) and, by symmetry, (column, row). Panics outside the
    /// envelope.
    pub fn add(&mut self, row: usize, column: usize, value: f64) {
        let (i, j) = if row >= column { (row, column) } else { (column, row) };
        assert!(j >= self.first[i], "entry ({i}, {j}) is outside the envelope");
        self.values[self.start[i] + j - self.first[i]] += value;
    }

    fn row(&self, i: usize) -> &[f64] {
        &self.values[self.start[i]..self.start[i + 1]]
    }

    /// Every row's non-zero entries, both triangles, rows and columns renumbered by `to` (for
    /// the matrix before it is factored).
    pub fn rows_sparse(&self, to: &[u32]) -> Vec<Vec<(u32, f64)>> {
        let mut rows = vec![Vec::new(); self.size()];
        for i in 0..self.size() {
            let fi = self.first[i];
            for (k, &a) in self.row(i).iter().enumerate() {
                let j = fi + k;
                if a != 0.0 {
                    rows[to[i] as usize].push((to[j], a));
                    if j != i {
                        rows[to[j] as usize].push((to[i], a));
                    }
                }
            }
        }
        rows
    }

    /// A x, for the matrix before it is factored.
    #[cfg(test)]
    pub fn multiply(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.size()];
        for i in 0..self.size() {
            let fi = self.first[i];
            let row = self.row(i);
            for (k, &a) in row.iter().enumerate() {
                let j = fi + k;
                y[i] += a * x[j];
                if j != i {
                    y[j] += a * x[i];
                }
            }
        }
        y
    }

    /// Replaces the matrix by its Cholesky factor.
    pub fn factor(&mut self) -> Result<(), NotPositiveDefinite> {
        for i in 0..self.size() {
            let fi = self.first[i];
            for j in fi..=i {
                let fj = self.first[j];
                let k0 = fi.max(fj);
                let (ri, rj) = (self.start[i], self.start[j]);
                let mut sum = self.values[ri + j - fi];
                for k in k0..j {
                    sum -= self.values[ri + k - fi] * self.values[rj + k - fj];
                }
                if j < i {
                    self.values[ri + j - fi] = sum / self.values[rj + j - fj];
                } else {
                    if sum <= 0.0 || !sum.is_finite() {
                        return Err(NotPositiveDefinite { row: i, pivot: sum });
                    }
                    self.values[ri + i - fi] = sum.sqrt();
                }
            }
        }
        Ok(())
    }

    /// Solves L Lᵀ x = b in place (b becomes x), with the factor made by [`Envelope::factor`].
    pub fn solve(&self, b: &mut [f64]) {
        let n = self.size();
        for i in 0..n {
            let row = self.row(i);
            let fi = self.first[i];
            let (off, diagonal) = row.split_at(i - fi);
            let sum: f64 = off.iter().zip(&b[fi..i]).map(|(l, y)| l * y).sum();
            b[i] = (b[i] - sum) / diagonal[0];
        }
        for i in (0..n).rev() {
            let row = self.row(i);
            let fi = self.first[i];
            let x = b[i] / row[i - fi];
            b[i] = x;
            for (y, l) in b[fi..i].iter_mut().zip(&row[..i - fi]) {
                *y -= l * x;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1D Laplacian plus the identity on a path numbered out of order.
    fn path_graph() -> Vec<Vec<usize>> {
        // path 3 - 0 - 4 - 1 - 2
        vec![vec![3, 4], vec![4, 2], vec![1], vec![0], vec![0, 1]]
    }

    #[test]
    fn reverse_cuthill_mckee_numbers_a_path_along_the_path() {
        let order = reverse_cuthill_mckee(&path_graph());
        let mut position = [0; 5];
        for (new, &old) in order.iter().enumerate() {
            position[old] = new;
        }
        for (v, ns) in path_graph().iter().enumerate() {
            for &w in ns {
                assert_eq!(position[v].abs_diff(position[w]), 1, "{order:?}");
            }
        }
    }

    #[test]
    #[allow(clippy::needless_range_loop)] // i and j index the dense matrix both ways
    fn the_factor_solves_the_matrix_it_was_made_from() {
        // A banded SPD matrix with a ragged envelope.
        let first = vec![0, 0, 1, 0, 2, 4];
        let n = first.len();
        let mut dense = vec![vec![0.0; n]; n];
        let mut a = Envelope::zeros(first.clone());
        for i in 0..n {
            for j in first[i]..i {
                let v = -0.3 - 0.1 * ((i * 7 + j * 3) % 5) as f64;
                a.add(i, j, v);
                dense[i][j] = v;
                dense[j][i] = v;
            }
        }
        for i in 0..n {
            let v = 4.0 + i as f64;
            a.add(i, i, v);
            dense[i][i] = v;
        }
        a.factor().unwrap();
        let b: Vec<f64> = (0..n).map(|i| 1.0 - 0.5 * i as f64).collect();
        let mut x = b.clone();
        a.solve(&mut x);
        for i in 0..n {
            let ax: f64 = (0..n).map(|j| dense[i][j] * x[j]).sum();
            assert!((ax - b[i]).abs() < 1e-12, "row {i}: {ax} vs {}", b[i]);
        }
    }

    #[test]
    fn a_matrix_that_is_not_positive_definite_is_refused_naming_the_row() {
        let mut a = Envelope::zeros(vec![0, 0]);
        a.add(0, 0, 1.0);
        a.add(1, 0, 2.0);
        a.add(1, 1, 1.0);
        assert_eq!(a.factor().unwrap_err().row, 1);
    }
}
