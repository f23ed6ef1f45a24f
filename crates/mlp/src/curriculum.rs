//! Curriculum: the order in which training admits patterns, weakest first.
//!
//! The paper (§3-4) quantises each muscle contraction and each expression between neutral
//! and full strength into 11 steps and "the learning pattern was increased gradually
//! according to strength of muscle parameter". Here each pattern carries a `strength`; the
//! distinct strength levels, sorted ascending, are divided into `stage_count` nearly equal
//! groups, and stage `s` holds every pattern of the first `s + 1` groups. So the first stage
//! holds only the weakest patterns, each stage adds the next stronger ones, and the last
//! holds all. Patterns of equal strength always enter together. With 11 levels `k/10` and
//! 11 stages, stage `s` holds the patterns of strength ≤ `s/10`.

/// Stages of a curriculum over `n` patterns: growing prefixes of the patterns sorted by
/// strength.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Curriculum {
    /// Pattern indices sorted by strength (stable, so equal strengths keep their order).
    order: Vec<usize>,
    /// `stage_ends[s]` is the number of patterns in stage `s`; strictly increasing, the last
    /// equal to `order.len()`.
    stage_ends: Vec<usize>,
}

impl Curriculum {
    /// A curriculum over patterns with the given strengths, in at most `stage_count` stages
    /// (fewer when there are fewer distinct strengths; `0` is taken as `1`). Strengths are
    /// ordered by [`f32::total_cmp`], so the ordering is total even for NaN, though training
    /// rejects non-finite strengths before building a curriculum.
    pub fn new(strengths: &[f32], stage_count: usize) -> Self {
        let mut order: Vec<usize> = (0..strengths.len()).collect();
        // `+ 0.0` turns −0 into +0, which total_cmp would otherwise place first.
        order.sort_by(|&a, &b| (strengths[a] + 0.0).total_cmp(&(strengths[b] + 0.0)));

        // level_ends[l] is the number of patterns of the weakest l + 1 strength levels.
        let mut level_ends = Vec::new();
        for (position, pair) in order.windows(2).enumerate() {
            if strengths[pair[0]] != strengths[pair[1]] {
                level_ends.push(position + 1);
            }
        }
        if !order.is_empty() {
            level_ends.push(order.len());
        }

        let levels = level_ends.len();
        let stages = stage_count.clamp(1, levels.max(1));
        let stage_ends = (1..=stages)
            .filter_map(|s| (s * levels).div_ceil(stages).checked_sub(1))
            .map(|last_level| level_ends[last_level])
            .collect();
        Self { order, stage_ends }
    }

    /// Number of stages; at least 1 unless there are no patterns.
    pub fn stage_count(&self) -> usize {
        self.stage_ends.len()
    }

    /// The pattern indices of each stage, weakest first; each stage starts with the whole of
    /// the previous one, and the last holds every pattern.
    pub fn stages(&self) -> impl ExactSizeIterator<Item = &[usize]> + '_ {
        self.stage_ends.iter().map(|&end| &self.order[..end])
    }
}
