//! The fluid process's side of the exchange: implements the fluid solver's
//! [`fluid::coupling::Coupling`] hook by talking to the particle process (see
//! `coupled_particles.rs` for the other side and the record layouts).

use crate::coupled_particles::{begin_state_fields, state_fields, FieldsLayout};
use crate::exchange::protocol::FLAG_FRAME;
use crate::exchange::{ExchangeError, Header, Kind, Transport};
use fluid::coupling::{self, Coupling, Iteration, Locator, ParticleSample};
use fluid::mesh::Mesh;
use fluid::nodes::{Nodes, Vec2};
use fluid::FluidError;
use std::time::{Duration, Instant};

/// Iterations before Aitken relaxation starts (plain updates converge the easy steps faster).
const AITKEN_FROM: usize = 1;

/// Values of a `Commit` acknowledgement before the probes (2D): kinetic energy, momentum,
/// wall impulse, weight.
const ACK_VALUES: usize = 7;

/// What the particle process reports at the end of a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct ParticleSide {
    /// Seconds of DEM work (sub-steps, rollbacks, commits).
    pub dem_seconds: f64,
    /// DEM sub-steps taken.
    pub dem_steps: u64,
    /// Seconds spent handling messages, DEM work and output included.
    pub busy_seconds: f64,
    /// Seconds writing VTK frames.
    pub output_seconds: f64,
}

/// The link to the particle process.
pub struct ParticleLink<'a> {
    link: &'a mut dyn Transport,
    timeout: Duration,
    /// Particle count.
    pub n: usize,
    x: Vec<Vec2>,
    v: Vec<Vec2>,
    committed_x: Vec<Vec2>,
    committed_v: Vec<Vec2>,
    committed_samples: Vec<ParticleSample>,
    f_pf_at_start: Vec<Vec2>,
    samples: Vec<ParticleSample>,
    volumes: Vec<f64>,
    /// Each particle's volume (sent once, with the answer to `Begin`).
    particle_volumes: Vec<f64>,
    /// What `Fields` carries for the scene's drag closure.
    layout: FieldsLayout,
    hints: Vec<u32>,
    outgoing: Vec<f64>,
    /// The free-surface records of `Fields` (its tail), gathered apart from the records.
    surface_tail: Vec<f64>,
    incoming: Vec<f64>,
    /// From the last `Commit` acknowledgement: the particles' kinetic energy, J/m.
    pub kinetic_energy: f64,
    /// Their momentum, N s/m.
    pub momentum: Vec2,
    /// The walls' impulse on them over the step, N s/m.
    pub wall_impulse: Vec2,
    /// Their weight, N/m.
    pub weight: Vec2,
    /// The particle probes.
    pub probes: Vec<f64>,
    /// Commits at or after this time ask for a VTK frame of the particles.
    pub next_frame: f64,
    /// Seconds spent in the coupling: waiting for the particle process and the work here.
    pub seconds: f64,
    /// Of which: the work here (location, interpolation, Eqs. 2 and 18, relaxation).
    pub local_seconds: f64,
    /// Step attempts rolled back.
    pub rollbacks: usize,
    /// Particles outside the fluid at the last iteration.
    pub outside: usize,
    /// Lower limit of n_f at a node.
    pub min_fraction: f64,
    /// Node-iterations at which n_f was held at `min_fraction`.
    pub limited: usize,
    force_scale: f64,
    f_pf_before: Vec<Vec2>,
    n_f_before: Vec<f64>,
    residual: Vec<f64>,
    residual_scratch: Vec<f64>,
    omega: f64,
    grad_p: Vec<Vec2>,
    /// Wall seconds the last `Fields` took to be answered, per second of its Δt.
    advance_rate: Option<f64>,
}

fn coupling_error(e: impl std::fmt::Display) -> FluidError {
    FluidError::Coupling(e.to_string())
}

impl<'a> ParticleLink<'a> {
    /// Opens the exchange: sends `Begin` and reads the particles at t = 0. `layout` is what
    /// `Fields` carries for the particles' drag closure.
    pub fn begin(
        link: &'a mut dyn Transport,
        timeout: Duration,
        force_scale: f64,
        probes: usize,
        layout: FieldsLayout,
    ) -> Result<ParticleLink<'a>, ExchangeError> {
        link.send(Header::new(Kind::Begin, 0, 0), &[])?;
        let mut incoming = Vec::new();
        let h = link.receive(timeout, &mut incoming)?;
        let bf = begin_state_fields(2);
        if h.kind() != Some(Kind::State) || h.fields as usize != bf || h.tail != 0 {
            return Err(ExchangeError::Protocol(format!(
                "expected the particles' State after Begin, got {:?} with {} values per record",
                h.kind(),
                h.fields
            )));
        }
        let n = h.records as usize;
        let particle_volumes = incoming.chunks_exact(bf).map(|r| r[bf - 1]).collect();
        let mut me = ParticleLink {
            link,
            timeout,
            n,
            x: vec![Vec2::zeros(); n],
            v: vec![Vec2::zeros(); n],
            committed_x: Vec::new(),
            committed_v: Vec::new(),
            committed_samples: Vec::new(),
            f_pf_at_start: Vec::new(),
            samples: Vec::with_capacity(n),
            volumes: Vec::new(),
            particle_volumes,
            layout,
            hints: vec![u32::MAX; n],
            outgoing: Vec::new(),
            surface_tail: Vec::new(),
            incoming,
            kinetic_energy: 0.0,
            momentum: Vec2::zeros(),
            wall_impulse: Vec2::zeros(),
            weight: Vec2::zeros(),
            probes: vec![f64::NAN; probes],
            next_frame: f64::INFINITY,
            seconds: 0.0,
            local_seconds: 0.0,
            rollbacks: 0,
            outside: 0,
            min_fraction: 0.2,
            limited: 0,
            force_scale,
            f_pf_before: Vec::new(),
            n_f_before: Vec::new(),
            residual: Vec::new(),
            residual_scratch: Vec::new(),
            omega: 0.5,
            grad_p: Vec::new(),
            advance_rate: None,
        };
        read_state(
            &me.incoming,
            bf,
            &me.particle_volumes,
            &mut me.x,
            &mut me.v,
            &mut me.samples,
        );
        me.committed_x.clone_from(&me.x);
        me.committed_v.clone_from(&me.v);
        me.committed_samples.clone_from(&me.samples);
        Ok(me)
    }

    /// Sets n_f (and its value at tⁿ, so D n_f/Dt starts at zero) from the particles at t = 0:
    /// the particles are in the fluid from the start, not arriving in the first step. (They
    /// have not advanced yet, so the drag they report is zero.)
    pub fn initialize(&mut self, nodes: &mut Nodes, mesh: &Mesh) -> Result<(), FluidError> {
        self.fraction_at_committed(nodes, mesh)
    }

    /// n_f, f^pf and the drag tangent per node (Eqs. 2 and 18) from the committed particles on
    /// the current mesh, and n_f at tⁿ from them.
    fn fraction_at_committed(&mut self, nodes: &mut Nodes, mesh: &Mesh) -> Result<(), FluidError> {
        let locator = Locator::new(nodes, mesh);
        let surface = coupling::Surface::new(nodes, mesh);
        self.distribute(nodes, mesh, &locator, &surface, true)?;
        nodes.n_f_old.clone_from(&nodes.n_f);
        Ok(())
    }

    /// Eqs. 2 and 18 on the current configuration, from the committed particles or from those
    /// of the last iteration.
    fn distribute(
        &mut self,
        nodes: &mut Nodes,
        mesh: &Mesh,
        locator: &Locator,
        surface: &coupling::Surface,
        committed: bool,
    ) -> Result<(), FluidError> {
        coupling::node_volumes(nodes, mesh, &mut self.volumes);
        let samples = if committed {
            &self.committed_samples
        } else {
            &self.samples
        };
        let d = coupling::particles_to_nodes(
            nodes,
            mesh,
            locator,
            surface,
            samples,
            &self.volumes,
            &mut self.hints,
            self.min_fraction,
        )?;
        self.outside = d.outside;
        self.limited += d.limited;
        Ok(())
    }

    fn call(&mut self, header: Header, expect: Kind) -> Result<Header, FluidError> {
        let t0 = Instant::now();
        self.link
            .send(header, &self.outgoing)
            .map_err(coupling_error)?;
        let sent = Instant::now();
        // The DEM advance takes about the wall time per simulated second of the last one
        // times this Δt (its sub-steps are fixed in length).
        if let (Kind::State, Some(rate)) = (expect, self.advance_rate) {
            self.link
                .expect_answer_in(Duration::from_secs_f64(rate * header.dt));
        }
        let h = if expect == Kind::State {
            // Read the particle state where it lies.
            let (n, sf) = (self.n, state_fields(2));
            let (x, v, samples) = (&mut self.x, &mut self.v, &mut self.samples);
            let volumes = &self.particle_volumes;
            self.link
                .receive_with(self.timeout, &mut |h, data| {
                    if h.kind() == Some(Kind::State)
                        && h.records as usize == n
                        && h.fields as usize == sf
                        && h.tail == 0
                    {
                        read_state(data, sf, volumes, x, v, samples);
                    }
                })
                .map_err(coupling_error)?
        } else {
            self.link
                .receive(self.timeout, &mut self.incoming)
                .map_err(coupling_error)?
        };
        self.seconds += t0.elapsed().as_secs_f64();
        if expect == Kind::State && header.dt > 0.0 {
            self.advance_rate = Some(sent.elapsed().as_secs_f64() / header.dt);
        }
        if h.kind() != Some(expect) {
            return Err(coupling_error(format!(
                "the particle process answered {:?} where {expect:?} was expected",
                h.kind()
            )));
        }
        if expect == Kind::State
            && (h.records as usize != self.n || h.fields as usize != state_fields(2) || h.tail != 0)
        {
            return Err(coupling_error(format!(
                "the particle state has {} × {} + {} values, expected {} × {}",
                h.records,
                h.fields,
                h.tail,
                self.n,
                state_fields(2)
            )));
        }
        Ok(h)
    }

    /// How the transport waits for the particle process, if it is shared memory.
    pub fn wait_policy(&self) -> Option<crate::exchange::Wait> {
        self.link.wait_policy()
    }

    /// Ends the exchange; returns what the particle process reports.
    pub fn shutdown(&mut self) -> Result<ParticleSide, FluidError> {
        self.outgoing.clear();
        self.call(Header::new(Kind::Shutdown, 0, 0), Kind::Ack)?;
        let at = |k: usize| self.incoming.get(k).copied().unwrap_or(0.0);
        Ok(ParticleSide {
            dem_seconds: at(0),
            dem_steps: at(1) as u64,
            busy_seconds: at(2),
            output_seconds: at(3),
        })
    }
}

/// A `State` payload (records of `sf` values) into positions, velocities and samples.
fn read_state(
    data: &[f64],
    sf: usize,
    volumes: &[f64],
    x: &mut [Vec2],
    v: &mut [Vec2],
    samples: &mut Vec<ParticleSample>,
) {
    samples.resize(
        x.len(),
        ParticleSample {
            x: Vec2::zeros(),
            volume: 0.0,
            drag: Vec2::zeros(),
            beta: 0.0,
        },
    );
    let records = data.chunks_exact(sf).zip(x.iter_mut().zip(v.iter_mut()));
    for (((r, (x, v)), s), &volume) in records.zip(samples.iter_mut()).zip(volumes) {
        *x = Vec2::new(r[0], r[1]);
        *v = Vec2::new(r[2], r[3]);
        *s = ParticleSample {
            x: *x,
            volume,
            drag: Vec2::new(r[4], r[5]),
            beta: r[6],
        };
    }
}

impl ParticleLink<'_> {
    /// Aitken-relaxed update of the exchanged fields (Irons & Tuck; Küttler & Wall 2008 for
    /// partitioned coupling): x^k = x^{k−1} + ω_k (x̃^k − x^{k−1}), with ω_k = 1 for the first [`AITKEN_FROM`] iterations and
    /// ω_k = −ω_{k−1} r^{k−1}·(r^k − r^{k−1}) / |r^k − r^{k−1}|², held in [0.1, 1]. Without it the
    /// fluid–particle iteration can swing from one iterate to the next where particles enter the
    /// water densely. Only the iteration changes: a converged step has x̃ = x.
    fn relax(&mut self, k: usize, nodes: &mut Nodes) {
        let n = nodes.len();
        // r = x̃ − x^{k−1} over (f^pf scaled by the force scale, n_f).
        // The residual of this iteration goes into the buffer of the one before last.
        let mut r = std::mem::take(&mut self.residual_scratch);
        r.clear();
        for j in 0..n {
            let df = (nodes.f_pf[j] - self.f_pf_before[j]) / self.force_scale;
            r.extend_from_slice(&[df.x, df.y, nodes.n_f[j] - self.n_f_before[j]]);
        }
        let omega = if k <= AITKEN_FROM || self.residual.len() != r.len() {
            1.0
        } else {
            let (mut num, mut den) = (0.0, 0.0);
            for (a, b) in self.residual.iter().zip(&r) {
                num += a * (b - a);
                den += (b - a) * (b - a);
            }
            if den > 0.0 {
                (-self.omega * num / den).clamp(0.1, 1.0)
            } else {
                self.omega
            }
        };
        for j in 0..n {
            nodes.f_pf[j] = self.f_pf_before[j] + (nodes.f_pf[j] - self.f_pf_before[j]) * omega;
            nodes.n_f[j] = self.n_f_before[j] + (nodes.n_f[j] - self.n_f_before[j]) * omega;
        }
        self.omega = omega;
        self.residual_scratch = std::mem::replace(&mut self.residual, r);
    }
}

impl Coupling for ParticleLink<'_> {
    /// n_f at tⁿ on this step's mesh, from the committed particles: the remesh at the start of
    /// the step changed the nodes' volumes (and added nodes with interpolated values), so n_f at
    /// tⁿ as the last step left it is not the particles' fraction on this mesh. Left so, the
    /// difference would count in D(ln n_f)/Dt as if the particles had moved it within the step:
    /// a spurious source in the mass balance of about the remesh's jump over Δt (measured on
    /// `particles_into_water.toml`: a short step to an output time turned it into 2,900 1/s and
    /// the run blew up). f^pf is redistributed from the committed drag the same way. Then the
    /// first iterate of n_f continues the last step's rate.
    fn predict(&mut self, it: Iteration, nodes: &mut Nodes, mesh: &Mesh) -> Result<(), FluidError> {
        let t0 = Instant::now();
        self.fraction_at_committed(nodes, mesh)?;
        coupling::predict_fluid_fraction(nodes, it.dt);
        self.local_seconds += t0.elapsed().as_secs_f64();
        self.seconds += t0.elapsed().as_secs_f64();
        Ok(())
    }

    fn iterate(
        &mut self,
        it: Iteration,
        nodes: &mut Nodes,
        mesh: &Mesh,
    ) -> Result<f64, FluidError> {
        let t0 = Instant::now();
        if it.k == 1 {
            self.f_pf_at_start.clone_from(&nodes.f_pf);
        }
        // Fluid at the particle centres (positions of the last iteration, tⁿ at k = 1).
        let locator = Locator::new(nodes, mesh);
        let surface = coupling::Surface::new(nodes, mesh);
        coupling::pressure_gradients(nodes, mesh, &mut self.grad_p);
        let layout = self.layout;
        self.outgoing.clear();
        self.surface_tail.clear();
        for i in 0..self.n {
            let located = locator.locate_near(nodes, mesh, self.x[i], &mut self.hints[i]);
            // The surface matters to a particle that may touch it during the step: within a
            // radius of where it was at the last iteration, plus twice what it moves in a step.
            let radius = (self.samples[i].volume / std::f64::consts::PI).sqrt();
            let moved = (self.x[i] - self.committed_x[i]).norm() + self.v[i].norm() * it.dt;
            let reach = radius + 2.0 * moved;
            match surface.seen_from(nodes, mesh, self.x[i], reach, located) {
                Some(s) => {
                    let f = coupling::fields_at(nodes, mesh, &self.grad_p, s.element, s.weights);
                    self.outgoing
                        .extend_from_slice(&[f.velocity.x, f.velocity.y, f.n_f]);
                    if layout.grad_p {
                        self.outgoing.extend_from_slice(&[f.grad_p.x, f.grad_p.y]);
                    }
                    if s.offset != f64::INFINITY {
                        self.surface_tail
                            .extend_from_slice(&[i as f64, s.normal.x, s.normal.y, s.offset]);
                    }
                }
                None => {
                    self.outgoing.extend_from_slice(&[0.0, 0.0, 1.0]);
                    if layout.grad_p {
                        self.outgoing.extend_from_slice(&[0.0, 0.0]);
                    }
                    self.surface_tail
                        .extend_from_slice(&[i as f64, 0.0, 0.0, f64::NEG_INFINITY]);
                }
            }
        }
        let tail = self.surface_tail.len();
        self.outgoing.extend_from_slice(&self.surface_tail);
        // The exchanged fields before this iteration, to measure their change.
        self.f_pf_before.clone_from(&nodes.f_pf);
        self.n_f_before.clone_from(&nodes.n_f);
        let mut h = Header::new(Kind::Fields, self.n, layout.fields());
        h.tail = tail as u64;
        h.step = it.step;
        h.iteration = it.k as u64;
        h.time = it.t;
        h.dt = it.dt;
        self.seconds += t0.elapsed().as_secs_f64();
        self.local_seconds += t0.elapsed().as_secs_f64();
        self.call(h, Kind::State)?;
        let t1 = Instant::now();
        // Eq. 2 and Eq. 18 on the configuration of this iteration.
        self.distribute(nodes, mesh, &locator, &surface, false)?;
        // Change of the exchanged fields over this iteration, measured before relaxation (the
        // raw fixed-point residual: relaxation must not make a step look converged) (Step 8
        // with the coupling):
        // f^pf relative to its size, with a floor of 1% of the fluid's weight per volume
        // ρ_f |g| (a particle-free region has no f^pf to be relative to), and n_f absolutely.
        let (mut df2, mut f2, mut dn2, mut count) = (0.0, 0.0, 0.0, 0usize);
        for j in 0..nodes.len() {
            if self.volumes[j] > 0.0 {
                df2 += (nodes.f_pf[j] - self.f_pf_before[j]).norm_squared();
                f2 += nodes.f_pf[j].norm_squared();
                dn2 += (nodes.n_f[j] - self.n_f_before[j]).powi(2);
                count += 1;
            }
        }
        let c = count.max(1) as f64;
        let change =
            ((df2 / c).sqrt() / (f2 / c).sqrt().max(self.force_scale)).max((dn2 / c).sqrt());
        self.relax(it.k, nodes);
        self.seconds += t1.elapsed().as_secs_f64();
        self.local_seconds += t1.elapsed().as_secs_f64();
        Ok(change)
    }

    fn accept(&mut self, it: Iteration) -> Result<(), FluidError> {
        self.outgoing.clear();
        let mut h = Header::new(Kind::Commit, 0, 0);
        h.step = it.step;
        h.time = it.t;
        h.dt = it.dt;
        if it.t + it.dt >= self.next_frame * (1.0 - 1e-12) {
            h.flags |= FLAG_FRAME;
        }
        self.call(h, Kind::Ack)?;
        let ack = &self.incoming;
        if ack.len() != ACK_VALUES + self.probes.len() {
            return Err(coupling_error(format!(
                "the commit acknowledgement has {} values, expected {}",
                ack.len(),
                ACK_VALUES + self.probes.len()
            )));
        }
        self.kinetic_energy = ack[0];
        self.momentum = Vec2::new(ack[1], ack[2]);
        self.wall_impulse = Vec2::new(ack[3], ack[4]);
        self.weight = Vec2::new(ack[5], ack[6]);
        self.probes.clear();
        self.probes.extend_from_slice(&ack[ACK_VALUES..]);
        self.committed_x.clone_from(&self.x);
        self.committed_v.clone_from(&self.v);
        self.committed_samples.clone_from(&self.samples);
        Ok(())
    }

    fn reject(&mut self, it: Iteration, nodes: &mut Nodes) -> Result<(), FluidError> {
        self.outgoing.clear();
        let mut h = Header::new(Kind::Rollback, 0, 0);
        h.step = it.step;
        self.call(h, Kind::Ack)?;
        self.rollbacks += 1;
        self.x.clone_from(&self.committed_x);
        self.v.clone_from(&self.committed_v);
        self.samples.clone_from(&self.committed_samples);
        nodes.n_f.clone_from(&nodes.n_f_old);
        if self.f_pf_at_start.len() == nodes.len() {
            nodes.f_pf.clone_from(&self.f_pf_at_start);
        }
        Ok(())
    }
}
