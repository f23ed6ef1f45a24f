//! Global minimum-cost assignment (the Hungarian algorithm).
//!
//! The solver is the shortest-augmenting-path form of Kuhn–Munkres with row and column
//! potentials (as in Jonker and Volgenant): rows are added one at a time and each is joined to
//! the matching by a Dijkstra-like search over reduced costs `cost[i][j] − u[i] − v[j] ≥ 0`.
//! It runs in O(n² m) for n ≤ m and is exact.
//!
//! Forbidden pairs (cost +∞, e.g. beyond a gating distance) are replaced by a finite cost
//! `BIG` larger than any sum of n allowed costs, so the solver first maximises the number of
//! allowed pairs and then minimises their total cost; pairs that land on a forbidden cell are
//! dropped from the answer.

/// Assigns rows to columns so that the number of allowed pairs is largest and, among such
/// assignments, the sum of their costs is smallest. Each row gets at most one column and each
/// column at most one row.
///
/// `cost` is row-major, `rows × cols`; a non-finite entry (+∞ or NaN) forbids that pair.
/// Returns, for each row, its column or `None`.
///
/// # Panics
/// If `cost.len() != rows * cols`.
pub fn min_cost_assignment(cost: &[f64], rows: usize, cols: usize) -> Vec<Option<usize>> {
    assert_eq!(cost.len(), rows * cols, "cost matrix is not rows × cols");
    let allowed = |c: f64| c.is_finite();
    let Some((lowest, highest)) =
        cost.iter().copied().filter(|&c| allowed(c)).fold(None, |acc: Option<(f64, f64)>, c| match acc {
            None => Some((c, c)),
            Some((lo, hi)) => Some((lo.min(c), hi.max(c))),
        })
    else {
        return vec![None; rows];
    };

    // Shift the allowed costs to [0, span] and price forbidden pairs above any n of them.
    let n = rows.min(cols);
    let span = highest - lowest;
    let big = (span + 1.0) * (n as f64 + 1.0);
    let transposed = rows > cols;
    let (short, long) = if transposed { (cols, rows) } else { (rows, cols) };
    let at = |i: usize, j: usize| {
        let c = if transposed { cost[j * cols + i] } else { cost[i * cols + j] };
        if allowed(c) { c - lowest } else { big }
    };
    let column_of_row = solve_short_by_long(short, long, at);

    let mut result = vec![None; rows];
    for (i, &j) in column_of_row.iter().enumerate() {
        let (row, col) = if transposed { (j, i) } else { (i, j) };
        if allowed(cost[row * cols + col]) {
            result[row] = Some(col);
        }
    }
    result
}

/// Hungarian algorithm for `n ≤ m`, finite costs: the column of each of the `n` rows.
fn solve_short_by_long(n: usize, m: usize, cost: impl Fn(usize, usize) -> f64) -> Vec<usize> {
    // 1-based rows and columns; column 0 is the virtual start of each augmenting path.
    let mut u = vec![0.0f64; n + 1];
    let mut v = vec![0.0f64; m + 1];
    let mut row_of_col = vec![0usize; m + 1];
    let mut prev_col = vec![0usize; m + 1];
    let mut min_reduced = vec![0.0f64; m + 1];
    let mut visited = vec![false; m + 1];
    for row in 1..=n {
        row_of_col[0] = row;
        let mut col0 = 0;
        min_reduced.fill(f64::INFINITY);
        visited.fill(false);
        loop {
            visited[col0] = true;
            let row0 = row_of_col[col0];
            let mut delta = f64::INFINITY;
            let mut col1 = 0;
            for col in 1..=m {
                if visited[col] {
                    continue;
                }
                let reduced = cost(row0 - 1, col - 1) - u[row0] - v[col];
                if reduced < min_reduced[col] {
                    min_reduced[col] = reduced;
                    prev_col[col] = col0;
                }
                if min_reduced[col] < delta {
                    delta = min_reduced[col];
                    col1 = col;
                }
            }
            for col in 0..=m {
                if visited[col] {
                    u[row_of_col[col]] += delta;
                    v[col] -= delta;
                } else {
                    min_reduced[col] -= delta;
                }
            }
            col0 = col1;
            if row_of_col[col0] == 0 {
                break;
            }
        }
        // Flip the augmenting path back to its start.
        loop {
            let col1 = prev_col[col0];
            row_of_col[col0] = row_of_col[col1];
            col0 = col1;
            if col0 == 0 {
                break;
            }
        }
    }
    let mut col_of_row = vec![0usize; n];
    for col in 1..=m {
        if row_of_col[col] != 0 {
            col_of_row[row_of_col[col] - 1] = col - 1;
        }
    }
    col_of_row
}
