//! Neighbour search: a cell grid builds a Verlet list of particle pairs (and particle–wall
//! candidates) closer than r_i + r_j + skin; the list is reused until some particle, plus the
//! fastest wall, has moved more than half the skin since the build. O(N) per build.
//!
//! Pairs are stored with i < j, sorted by (i, j), so contact histories carry over from one
//! build to the next by a merge, and every force sum runs in a fixed order (the result does not
//! depend on the number of threads).

use crate::particles::Particles;
use crate::space::Space;
use crate::walls::Wall;

/// The Verlet lists and the contact histories they carry.
#[derive(Debug)]
pub struct Neighbours<S: Space> {
    /// Verlet skin, m.
    pub skin: f64,
    /// Number of builds so far.
    pub builds: u64,
    /// First particle of each pair (i < j).
    pub pair_i: Vec<u32>,
    /// Second particle of each pair.
    pub pair_j: Vec<u32>,
    /// Shear displacement of each pair (zero while not touching).
    pub pair_shear: Vec<S::Vector>,
    /// `pair_start[i]..pair_start[i + 1]`: the pairs whose first particle is i.
    pub pair_start: Vec<u32>,
    /// `second_start[j]..second_start[j + 1]` indexes `second_pairs`: the pairs whose second
    /// particle is j, in increasing pair order.
    pub second_start: Vec<u32>,
    /// Pair indices grouped by second particle.
    pub second_pairs: Vec<u32>,
    /// Particle of each wall candidate.
    pub wall_particle: Vec<u32>,
    /// Wall of each wall candidate.
    pub wall_index: Vec<u32>,
    /// Shear displacement of each wall candidate.
    pub wall_shear: Vec<S::Vector>,
    /// `wall_start[i]..wall_start[i + 1]`: the wall candidates of particle i.
    pub wall_start: Vec<u32>,
    x_at_build: Vec<S::Vector>,
    walls_at_build: Vec<S::Vector>,
}

clone_in_place!(Neighbours {
    skin,
    builds,
    pair_i,
    pair_j,
    pair_shear,
    pair_start,
    second_start,
    second_pairs,
    wall_particle,
    wall_index,
    wall_shear,
    wall_start,
    x_at_build,
    walls_at_build,
});

impl<S: Space> Neighbours<S> {
    /// Empty lists with the given skin; call [`Neighbours::build`] before use.
    pub fn new(skin: f64) -> Self {
        Neighbours {
            skin,
            builds: 0,
            pair_i: Vec::new(),
            pair_j: Vec::new(),
            pair_shear: Vec::new(),
            pair_start: vec![0],
            second_start: vec![0],
            second_pairs: Vec::new(),
            wall_particle: Vec::new(),
            wall_index: Vec::new(),
            wall_shear: Vec::new(),
            wall_start: vec![0],
            x_at_build: Vec::new(),
            walls_at_build: Vec::new(),
        }
    }

    /// True if the lists may miss a contact: a particle moved, relative to the walls, more than
    /// half the skin since the last build.
    pub fn outdated(&self, particles: &Particles<S>, walls: &[Wall<S>]) -> bool {
        if self.x_at_build.len() != particles.len() {
            return true;
        }
        let max2 = self.max_displacement2(particles, 0..particles.len());
        self.outdated_after(max2, walls)
    }

    /// The largest squared displacement since the build over particles `range`.
    pub fn max_displacement2(
        &self,
        particles: &Particles<S>,
        range: std::ops::Range<usize>,
    ) -> f64 {
        if self.x_at_build.len() != particles.len() {
            return f64::INFINITY;
        }
        particles.x[range.clone()]
            .iter()
            .zip(&self.x_at_build[range])
            .map(|(&x, &x0)| S::norm2(x - x0))
            .fold(0.0, f64::max)
    }

    /// [`Neighbours::outdated`] given the largest squared particle displacement.
    pub fn outdated_after(&self, max2: f64, walls: &[Wall<S>]) -> bool {
        if self.walls_at_build.len() != walls.len() || !max2.is_finite() {
            return true;
        }
        let wall = walls
            .iter()
            .zip(&self.walls_at_build)
            .map(|(w, &o)| S::norm2(w.offset - o))
            .fold(0.0, f64::max);
        max2.sqrt() + wall.sqrt() > 0.5 * self.skin
    }

    /// Rebuilds the lists for the current positions, keeping the histories of pairs that stay.
    /// With a non-finite position (a diverged run) the lists are left as they are: the solver
    /// reports the divergence at the end of its step.
    pub fn build(&mut self, particles: &Particles<S>, walls: &[Wall<S>]) {
        if particles
            .x
            .iter()
            .any(|x| (0..S::DIM).any(|k| !x[k].is_finite()))
        {
            return;
        }
        let n = particles.len();
        let (pair_i, pair_j, pair_start) = candidate_pairs(particles, self.skin);
        // Carry the shear histories over (both lists sorted by (i, j)).
        let mut pair_shear = vec![S::zero(); pair_j.len()];
        if self.pair_start.len() == n + 1 {
            for i in 0..n {
                let old = self.pair_start[i] as usize..self.pair_start[i + 1] as usize;
                let mut k_old = old.start;
                for k in pair_start[i] as usize..pair_start[i + 1] as usize {
                    while k_old < old.end && self.pair_j[k_old] < pair_j[k] {
                        k_old += 1;
                    }
                    if k_old < old.end && self.pair_j[k_old] == pair_j[k] {
                        pair_shear[k] = self.pair_shear[k_old];
                    }
                }
            }
        }
        // Pairs grouped by their second particle, in pair order (a counting sort).
        let mut second_start = vec![0u32; n + 1];
        for &j in &pair_j {
            second_start[j as usize + 1] += 1;
        }
        for j in 0..n {
            second_start[j + 1] += second_start[j];
        }
        let mut fill = second_start.clone();
        let mut second_pairs = vec![0u32; pair_j.len()];
        for (k, &j) in pair_j.iter().enumerate() {
            second_pairs[fill[j as usize] as usize] = k as u32;
            fill[j as usize] += 1;
        }
        // Wall candidates, by particle then wall; histories carried over the same way.
        let mut wall_particle = Vec::new();
        let mut wall_index = Vec::new();
        let mut wall_shear = Vec::new();
        let mut wall_start = Vec::with_capacity(n + 1);
        wall_start.push(0u32);
        let keep_walls = self.wall_start.len() == n + 1;
        for i in 0..n {
            let reach = particles.radius[i] + self.skin;
            let (old_start, old_end) = if keep_walls {
                (self.wall_start[i] as usize, self.wall_start[i + 1] as usize)
            } else {
                (0, 0)
            };
            let mut k_old = old_start;
            for (w, wall) in walls.iter().enumerate() {
                if wall.touch(particles.x[i], reach).is_none() {
                    continue;
                }
                while k_old < old_end && (self.wall_index[k_old] as usize) < w {
                    k_old += 1;
                }
                let shear = if k_old < old_end && self.wall_index[k_old] as usize == w {
                    self.wall_shear[k_old]
                } else {
                    S::zero()
                };
                wall_particle.push(i as u32);
                wall_index.push(w as u32);
                wall_shear.push(shear);
            }
            wall_start.push(wall_particle.len() as u32);
        }
        *self = Neighbours {
            skin: self.skin,
            builds: self.builds + 1,
            pair_i,
            pair_j,
            pair_shear,
            pair_start,
            second_start,
            second_pairs,
            wall_particle,
            wall_index,
            wall_shear,
            wall_start,
            x_at_build: particles.x.clone(),
            walls_at_build: walls.iter().map(|w| w.offset).collect(),
        };
    }
}

/// All pairs i < j with |x_i − x_j| < r_i + r_j + skin, sorted by (i, j), with the start of
/// each i's run. A uniform grid of cells of the largest cut-off, counting-sorted; if the
/// particles are so spread out that the grid would have more than 4N + 1024 cells, the cells
/// grow (still correct, only slower).
fn candidate_pairs<S: Space>(p: &Particles<S>, skin: f64) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
    let n = p.len();
    let d = S::DIM;
    let mut pair_i = Vec::new();
    let mut pair_j = Vec::new();
    let mut pair_start = Vec::with_capacity(n + 1);
    pair_start.push(0u32);
    if n == 0 {
        return (pair_i, pair_j, pair_start);
    }
    let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for x in &p.x {
        for k in 0..d {
            lo[k] = lo[k].min(x[k]);
            hi[k] = hi[k].max(x[k]);
        }
    }
    let mut cell = 2.0 * r_max + skin;
    let mut dims = [1usize; 3];
    loop {
        let mut cells = 1usize;
        for k in 0..d {
            // Saturating: a particle flung far away (a diverging run, reported by the caller's
            // finiteness check) must not wrap the count to zero cells.
            dims[k] = (((hi[k] - lo[k]) / cell) as usize).saturating_add(1);
            cells = cells.saturating_mul(dims[k]);
        }
        if cells <= 4 * n + 1024 {
            break;
        }
        cell *= 2.0;
    }
    let coord = |x: &S::Vector| {
        let mut c = [0usize; 3];
        for k in 0..d {
            c[k] = (((x[k] - lo[k]) / cell) as usize).min(dims[k] - 1);
        }
        c
    };
    let linear = |c: [usize; 3]| c[0] + dims[0] * (c[1] + dims[1] * c[2]);
    let cells = dims[0] * dims[1] * dims[2];
    let mut start = vec![0u32; cells + 1];
    let cell_of: Vec<usize> = p.x.iter().map(|x| linear(coord(x))).collect();
    for &c in &cell_of {
        start[c + 1] += 1;
    }
    for c in 0..cells {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut sorted = vec![0u32; n];
    for (i, &c) in cell_of.iter().enumerate() {
        sorted[fill[c] as usize] = i as u32;
        fill[c] += 1;
    }
    let mut found: Vec<u32> = Vec::new();
    for i in 0..n {
        let ci = coord(&p.x[i]);
        found.clear();
        let span = |k: usize| {
            if k < d {
                ci[k].saturating_sub(1)..=(ci[k] + 1).min(dims[k] - 1)
            } else {
                0..=0
            }
        };
        for cz in span(2) {
            for cy in span(1) {
                for cx in span(0) {
                    let c = linear([cx, cy, cz]);
                    for &j in &sorted[start[c] as usize..start[c + 1] as usize] {
                        if j as usize <= i {
                            continue;
                        }
                        let reach = p.radius[i] + p.radius[j as usize] + skin;
                        if S::norm2(p.x[i] - p.x[j as usize]) < reach * reach {
                            found.push(j);
                        }
                    }
                }
            }
        }
        found.sort_unstable();
        pair_i.extend(std::iter::repeat_n(i as u32, found.len()));
        pair_j.extend_from_slice(&found);
        pair_start.push(pair_j.len() as u32);
    }
    (pair_i, pair_j, pair_start)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Class;
    use crate::space::Space3;
    use nalgebra::Vector3;

    /// A particle flung absurdly far (a diverging run) does not break the grid: the pair of
    /// touching particles is still found. (The cell count used to wrap to zero and panic.)
    #[test]
    fn a_particle_far_away_does_not_break_the_grid() {
        let mut p = Particles::<Space3>::default();
        for (id, x) in [(0, 0.0), (1, 0.015), (2, 1e300)] {
            let at = Vector3::new(x, 0.0, 0.0);
            p.push(id, at, Vector3::zeros(), 0.01, 1.0, 0, Class::Macroscopic);
        }
        let (pi, pj, _) = candidate_pairs(&p, 0.001);
        assert_eq!((pi, pj), (vec![0], vec![1]));
    }

    /// The grid finds exactly the pairs a brute-force search finds.
    #[test]
    fn grid_matches_brute_force() {
        let mut p = Particles::<Space3>::default();
        let mut s = 12345u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for id in 0..600 {
            let x = Vector3::new(next(), next() * 0.5, next() * 0.2);
            p.push(
                id,
                x,
                Vector3::zeros(),
                0.01 + 0.02 * next(),
                1.0,
                0,
                Class::Macroscopic,
            );
        }
        let skin = 0.005;
        let (pi, pj, _) = candidate_pairs(&p, skin);
        let mut brute = Vec::new();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let reach = p.radius[i] + p.radius[j] + skin;
                if (p.x[i] - p.x[j]).norm_squared() < reach * reach {
                    brute.push((i as u32, j as u32));
                }
            }
        }
        let grid: Vec<(u32, u32)> = pi.into_iter().zip(pj).collect();
        assert!(!brute.is_empty());
        assert_eq!(grid, brute);
    }
}
