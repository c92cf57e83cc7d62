//! LIGGGHTS 3.8 as a particle backend, driven through its C library (`libliggghts`, feature
//! `liggghts`). The scene is checked and translated into LIGGGHTS commands from typed values:
//! an invalid command makes LIGGGHTS exit the whole process without a message, so nothing
//! reaches it that has not been checked here first. The native solver built from the same
//! scene holds the initial particles (lattices, jitter, seeds) and, after every advance, the
//! state LIGGGHTS computed, so probes and VTK frames are the same code for both backends.
//!
//! Coupled scenes take per-atom fluid forces linear in the velocity ([`LinearFluidForce`]) and
//! roll back by restart files ([`LiggghtsDem::save`], [`LiggghtsDem::restore`]).
//!
//! What runs so far: scenes of spheres (3D) or discs (2D: `dimension 2`, `fix enforce2d`),
//! with the Hertz–Mindlin law (`model hertz`) or the linear law at a given stiffness for
//! particles of one size (`model hooke/stiffness`, absolute damping per kind of contact), one
//! material and fixed planes normal to an axis. Everything else is refused before the run
//! starts, with the field that asks for it ([`check`]). LIGGGHTS' 2D discs follow the
//! conventions of ours: mass ρ π r² per metre of thickness, moment of inertia ½ m r².

use crate::config::{DemConfig, WallConfig};
use crate::contact::ContactLaw;
use crate::particles::Class;
use crate::probes::ParticleProbe;
use crate::space::Space;
use crate::Dem;
use std::ffi::{c_char, c_int, c_void, CString};
use std::path::Path;
use thiserror::Error;

/// What can go wrong with the LIGGGHTS backend.
#[derive(Debug, Error)]
pub enum LiggghtsError {
    /// The scene asks for something this backend cannot do (yet).
    #[error("`{field}`: the LIGGGHTS backend {message}")]
    Unsupported {
        /// Dotted path of the scene field.
        field: String,
        /// What it cannot do.
        message: String,
    },
    /// The library did not start or answer as expected.
    #[error("LIGGGHTS: {0}")]
    Library(String),
}

fn unsupported(field: impl Into<String>, message: impl Into<String>) -> LiggghtsError {
    LiggghtsError::Unsupported {
        field: field.into(),
        message: message.into(),
    }
}

/// The functions of `/usr/include/liggghts/library.h` that we use, declared here: the header
/// includes `mpi.h`, which `libliggghts-dev` does not install.
mod ffi {
    use super::{c_char, c_int, c_void};
    #[link(name = "liggghts")]
    extern "C" {
        pub fn lammps_open_no_mpi(argc: c_int, argv: *mut *mut c_char, ptr: *mut *mut c_void);
        pub fn lammps_close(ptr: *mut c_void);
        pub fn lammps_command(ptr: *mut c_void, cmd: *const c_char) -> *mut c_char;
        pub fn lammps_get_natoms(ptr: *mut c_void) -> c_int;
        pub fn lammps_extract_atom(ptr: *mut c_void, name: *const c_char) -> *mut c_void;
        pub fn lammps_extract_global(ptr: *mut c_void, name: *const c_char) -> *mut c_void;
        pub fn lammps_extract_fix(
            ptr: *mut c_void,
            id: *const c_char,
            style: c_int,
            kind: c_int,
            i: c_int,
            j: c_int,
        ) -> *mut c_void;
        pub fn lammps_gather_atoms(
            ptr: *mut c_void,
            name: *const c_char,
            kind: c_int,
            count: c_int,
            data: *mut c_void,
        );
        pub fn lammps_scatter_atoms(
            ptr: *mut c_void,
            name: *const c_char,
            kind: c_int,
            count: c_int,
            data: *mut c_void,
        );
    }
}

/// `lammps_gather_atoms` type code of doubles.
const DOUBLE: c_int = 1;

/// One LIGGGHTS instance. Its screen output is off (the particle process's standard output
/// carries the progress protocol); its log goes to a file. LIGGGHTS writes the errors that all
/// processes raise (`Error::all`, a bad command) to the log before it exits; those of one
/// process (`Error::one`, e.g. a restart file it cannot open) only to the screen, and a screen
/// file would lose them (MPI_Abort exits without flushing it).
struct Library {
    handle: *mut c_void,
}

impl Library {
    fn open(log: &Path) -> Result<Library, LiggghtsError> {
        let log = plain_path(log)?;
        let args: Vec<CString> = ["liggghts", "-screen", "none", "-echo", "none", "-log", &log]
            .iter()
            .map(|a| CString::new(*a).expect("no NUL"))
            .collect();
        let mut argv: Vec<*mut c_char> = args.iter().map(|a| a.as_ptr() as *mut c_char).collect();
        let mut handle = std::ptr::null_mut();
        // SAFETY: argv holds `args.len()` valid C strings that outlive the call; LIGGGHTS
        // copies what it keeps.
        unsafe { ffi::lammps_open_no_mpi(argv.len() as c_int, argv.as_mut_ptr(), &mut handle) };
        if handle.is_null() {
            return Err(LiggghtsError::Library("lammps_open_no_mpi failed".into()));
        }
        Ok(Library { handle })
    }

    /// Runs one command. Only commands built in this module from checked values come here.
    fn command(&mut self, cmd: &str) {
        let c = CString::new(cmd).expect("commands are built without NUL");
        // SAFETY: the handle is open; the string is valid for the call.
        unsafe { ffi::lammps_command(self.handle, c.as_ptr()) };
    }

    fn natoms(&self) -> usize {
        // SAFETY: the handle is open.
        unsafe { ffi::lammps_get_natoms(self.handle) as usize }
    }

    /// Atoms owned by this (the only) process.
    fn nlocal(&self) -> usize {
        let name = CString::new("nlocal").expect("no NUL");
        // SAFETY: `nlocal` is an int of the open instance.
        unsafe {
            let p = ffi::lammps_extract_global(self.handle, name.as_ptr()) as *const c_int;
            assert!(!p.is_null(), "LIGGGHTS has no nlocal");
            *p as usize
        }
    }

    /// `count` doubles per atom of per-atom quantity `name`, in atom id order.
    fn gather(&self, name: &str, count: usize, out: &mut Vec<f64>) {
        out.resize(self.natoms() * count, 0.0);
        let c = CString::new(name).expect("no NUL");
        // SAFETY: `out` holds natoms × count doubles, as LIGGGHTS writes them.
        unsafe {
            ffi::lammps_gather_atoms(
                self.handle,
                c.as_ptr(),
                DOUBLE,
                count as c_int,
                out.as_mut_ptr() as *mut c_void,
            )
        };
    }

    /// Sets per-atom quantity `name` from `data` (`count` doubles per atom, in id order).
    fn scatter(&mut self, name: &str, count: usize, data: &mut [f64]) {
        assert_eq!(data.len(), self.natoms() * count, "one value set per atom");
        let c = CString::new(name).expect("no NUL");
        // SAFETY: `data` holds natoms × count doubles, as LIGGGHTS reads them.
        unsafe {
            ffi::lammps_scatter_atoms(
                self.handle,
                c.as_ptr(),
                DOUBLE,
                count as c_int,
                data.as_mut_ptr() as *mut c_void,
            )
        };
    }
}

impl Library {
    /// Writes `row(id − 1)` (`N` values per atom) into the per-atom array of `fix
    /// property/atom` `fix`, whose rows are in LIGGGHTS' local order: each row is found by its
    /// atom's id.
    fn write_fix_rows<const N: usize>(&mut self, fix: &str, row: impl Fn(usize) -> [f64; N]) {
        let n = self.nlocal();
        assert_eq!(n, self.natoms(), "a serial run owns every atom");
        let name = CString::new("id").expect("no NUL");
        let id = CString::new(fix).expect("no NUL");
        // SAFETY: in a serial run the `nlocal` local atoms are all atoms; `id` is their
        // int tag array and the fix's per-atom array (style 1, type 2) has a row of N doubles
        // for each, as the fix was declared with N values. Both are extracted anew after any
        // run or restore, which may reallocate them.
        unsafe {
            let tags = ffi::lammps_extract_atom(self.handle, name.as_ptr()) as *const c_int;
            let rows =
                ffi::lammps_extract_fix(self.handle, id.as_ptr(), 1, 2, 0, 0) as *mut *mut f64;
            assert!(
                !tags.is_null() && !rows.is_null(),
                "fix {fix} has no per-atom array"
            );
            for i in 0..n {
                let tag = *tags.add(i) as usize;
                let out = std::slice::from_raw_parts_mut(*rows.add(i), N);
                out.copy_from_slice(&row(tag - 1));
            }
        }
    }
}

impl Drop for Library {
    fn drop(&mut self) {
        // SAFETY: the handle is open and closed once.
        unsafe { ffi::lammps_close(self.handle) };
    }
}

/// Whether LIGGGHTS can run the particles of a scene of dimension `dim`: the first field that
/// asks for something it cannot do, as an error.
pub fn check(cfg: &DemConfig, dim: u32) -> Result<(), LiggghtsError> {
    if dim != 2 && dim != 3 {
        return Err(unsupported("dimension", "runs 2D and 3D scenes only"));
    }
    if let ContactLaw::Linear(s) = &cfg.contact {
        if s.normal_stiffness.is_none() {
            return Err(unsupported(
                "particles.contact.normal_stiffness",
                "maps the linear law with a given `normal_stiffness` only (`model \
                 hooke/stiffness`)",
            ));
        }
        // hooke/stiffness damps with one γ per pair of atom types; ours depends on the pair's
        // effective mass, which is one value per kind of contact only if all particles are
        // alike.
        let radii: Vec<(String, f64)> = cfg
            .lattice
            .iter()
            .enumerate()
            .map(|(k, l)| (format!("particles.lattice[{k}].radius"), l.radius))
            .chain(
                cfg.single
                    .iter()
                    .enumerate()
                    .map(|(k, s)| (format!("particles.single[{k}].radius"), s.radius)),
            )
            .collect();
        for (field, r) in &radii {
            if *r != radii[0].1 {
                return Err(unsupported(
                    field.clone(),
                    "maps the linear law for particles of one size only (its damping is per \
                     pair of atom types, ours per pair of masses)",
                ));
            }
        }
    }
    if cfg.materials.len() != 1 {
        return Err(unsupported(
            "particles.materials",
            "supports one material for now",
        ));
    }
    if cfg.materials[0].rolling_friction != 0.0 {
        return Err(unsupported(
            "particles.materials[0].rolling_friction",
            "has no rolling resistance of ours (LIGGGHTS' `cdt` and `epsd` models differ)",
        ));
    }
    let classes = cfg
        .lattice
        .iter()
        .map(|l| (l.class, "lattice"))
        .chain(cfg.single.iter().map(|s| (s.class, "single")));
    for (k, (class, kind)) in classes.enumerate() {
        if class != Class::Macroscopic {
            return Err(unsupported(
                format!("particles.{kind}[{k}].class"),
                "runs macroscopic particles only",
            ));
        }
    }
    plane_walls(cfg)?;
    for (k, p) in cfg.probes.iter().enumerate() {
        if matches!(p, ParticleProbe::ContactTime { .. }) {
            return Err(unsupported(
                format!("particles.probes[{k}]"),
                "does not report contact times",
            ));
        }
    }
    Ok(())
}

/// A wall as LIGGGHTS runs it (`fix wall/gran ... primitive`): the plane normal to `axis` at
/// `at`. A segment of a polyline becomes the infinite plane through it; `span` keeps the
/// segment's extent (along the axis `span.0`) so that a particle reaching the plane beyond the
/// segment's ends is an error, not a silent contact with a wall that is not there.
#[derive(Debug, Clone)]
struct PlaneWall {
    axis: usize,
    at: f64,
    span: Option<(usize, f64, f64)>,
    field: String,
}

/// The scene's walls as planes, or the first one that is not a fixed plane normal to an axis
/// (or a polyline of segments parallel to x or y).
fn plane_walls(cfg: &DemConfig) -> Result<Vec<PlaneWall>, LiggghtsError> {
    let mut planes = Vec::new();
    for (k, w) in cfg.walls.iter().enumerate() {
        let field = format!("particles.walls[{k}]");
        let velocity = match w {
            WallConfig::Plane { velocity, .. }
            | WallConfig::Polyline { velocity, .. }
            | WallConfig::Triangle { velocity, .. } => velocity,
        };
        if velocity
            .as_ref()
            .is_some_and(|v| v.iter().any(|c| *c != 0.0))
        {
            return Err(unsupported(
                format!("{field}.velocity"),
                "has fixed walls only for now",
            ));
        }
        match w {
            WallConfig::Plane { point, normal, .. } => {
                let axis = axis_of(normal).ok_or_else(|| {
                    unsupported(
                        format!("{field}.normal"),
                        "has planes normal to x, y or z only (`fix wall/gran ... primitive`)",
                    )
                })?;
                planes.push(PlaneWall {
                    axis,
                    at: point[axis],
                    span: None,
                    field,
                });
            }
            WallConfig::Polyline { points, closed, .. } => {
                let n = points.len();
                let segments = if *closed { n } else { n.saturating_sub(1) };
                for s in 0..segments {
                    let (a, b) = (&points[s], &points[(s + 1) % n]);
                    if a == b {
                        continue;
                    }
                    let field = format!("{field}.points[{s}..{}]", (s + 1) % n);
                    let (axis, along) = if a[0] == b[0] {
                        (0, 1)
                    } else if a[1] == b[1] {
                        (1, 0)
                    } else {
                        return Err(unsupported(
                            field,
                            "has segments parallel to x or y only (each becomes a plane)",
                        ));
                    };
                    planes.push(PlaneWall {
                        axis,
                        at: a[axis],
                        span: Some((along, a[along].min(b[along]), a[along].max(b[along]))),
                        field,
                    });
                }
            }
            WallConfig::Triangle { .. } => {
                return Err(unsupported(
                    format!("{field}.kind"),
                    "has plane and polyline walls only for now",
                ))
            }
        }
    }
    // Walls on one plane are one wall: two collinear segments of a polyline (or a plane given
    // twice) would otherwise push twice, and a particle on one segment would be "beyond the
    // ends" of the other. Their spans are joined (the segments of one straight wall touch).
    let mut merged: Vec<PlaneWall> = Vec::new();
    for w in planes {
        match merged.iter_mut().find(|m| m.axis == w.axis && m.at == w.at) {
            Some(m) => {
                m.span = match (m.span, w.span) {
                    (Some((k, a, b)), Some((_, c, d))) => Some((k, a.min(c), b.max(d))),
                    _ => None,
                };
                m.field = format!("{} and {}", m.field, w.field);
            }
            None => merged.push(w),
        }
    }
    Ok(merged)
}

/// The axis (0, 1, 2) a normal lies along, if it does.
fn axis_of(normal: &[f64]) -> Option<usize> {
    let n = normal.iter().map(|c| c * c).sum::<f64>().sqrt();
    (0..normal.len()).find(|&k| (normal[k].abs() - n).abs() <= 1e-12 * n)
}

/// A number as LIGGGHTS reads it back exactly.
fn num(x: f64) -> String {
    format!("{x:e}")
}

/// The fluid's force on one particle over a step, linear in the particle's velocity v:
/// F = β (u − v) + b. The coupling linearizes the drag law at the particle's last iterate (β is
/// |F_d| / |slip| there) and puts buoyancy into b; LIGGGHTS then evaluates F with v at every
/// sub-step (`fix addforce` with atom-style variables of a `fix property/atom`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LinearFluidForce {
    /// β, kg/s (per metre in 2D).
    pub beta: f64,
    /// u, m/s (z = 0 in 2D).
    pub velocity: [f64; 3],
    /// b, N (per metre in 2D).
    pub rest: [f64; 3],
}

/// The commands that apply [`LinearFluidForce`]s: per atom β, u and b in `fix fluid`.
const FLUID_FORCE: [&str; 5] = [
    "fix fluid all property/atom fluid vector yes no no 0 0 0 0 0 0 0",
    "variable fx atom f_fluid[1]*(f_fluid[2]-vx)+f_fluid[5]",
    "variable fy atom f_fluid[1]*(f_fluid[3]-vy)+f_fluid[6]",
    "variable fz atom f_fluid[1]*(f_fluid[4]-vz)+f_fluid[7]",
    "fix fluidforce all addforce v_fx v_fy v_fz",
];

/// The particles of a scene, run by LIGGGHTS.
pub struct LiggghtsDem {
    lib: Library,
    dt: f64,
    steps: u64,
    /// Time reached, s.
    time: f64,
    /// The time step of the last run (`dt`, or less to end a step exactly on its time).
    step_dt: f64,
    /// No run since the setup or a restore: the next one sets up neighbour lists and forces.
    fresh: bool,
    prelude: Vec<String>,
    physics: Vec<String>,
    forces: Vec<String>,
    /// The last restart file and the step count and time it holds.
    saved: Option<(String, u64, f64)>,
    /// Whether fluid forces are applied ([`LiggghtsDem::set_fluid_forces`]).
    fluid: bool,
    walls: Vec<PlaneWall>,
    /// How far beyond its radius a particle counts as at a wall (the neighbour skin), m.
    reach: f64,
    scratch: Vec<f64>,
}

/// Commands before the box (units … communicate).
const PRELUDE: usize = 7;

/// A path LIGGGHTS can read in a command: UTF-8 without whitespace.
fn plain_path(path: &Path) -> Result<String, LiggghtsError> {
    // `*` and `%` in a restart file name are LIGGGHTS' step and process wildcards.
    path.to_str()
        .filter(|s| {
            !s.is_empty() && !s.contains(|c: char| c.is_whitespace() || c == '*' || c == '%')
        })
        .map(str::to_string)
        .ok_or_else(|| {
            LiggghtsError::Library(format!(
                "the path {} must be UTF-8 without spaces, `*` or `%`",
                path.display()
            ))
        })
}

impl LiggghtsDem {
    /// Sets LIGGGHTS up with the scene's particles as the native solver `dem` built them (its
    /// time step, positions, velocities, radii, masses), logging to `log`; with `fluid`, ready
    /// for [`LiggghtsDem::set_fluid_forces`] (zero until set).
    pub fn new<S: Space>(
        cfg: &DemConfig,
        dem: &Dem<S>,
        log: &Path,
        fluid: bool,
    ) -> Result<LiggghtsDem, LiggghtsError> {
        check(cfg, S::DIM as u32)?;
        let mut lib = Library::open(log)?;
        let p = dem.particles();
        let m = &cfg.materials[0];
        let flat = S::DIM == 2;
        // A box around the particles and the wall points; shrink-wrapped boundaries (`m`)
        // follow the particles beyond it. In 2D the box is periodic in z around z = 0.
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [-f64::INFINITY; 3]);
        let mut r_max: f64 = 0.0;
        for i in 0..p.len() {
            let x = S::to_xyz(p.x[i]);
            for k in 0..3 {
                lo[k] = lo[k].min(x[k] - p.radius[i]);
                hi[k] = hi[k].max(x[k] + p.radius[i]);
            }
            r_max = r_max.max(p.radius[i]);
        }
        let walls = plane_walls(cfg)?;
        for w in &walls {
            lo[w.axis] = lo[w.axis].min(w.at);
            hi[w.axis] = hi[w.axis].max(w.at);
        }
        let extent = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        for k in 0..3 {
            lo[k] -= 0.05 * extent;
            hi[k] += 0.05 * extent;
        }
        if flat {
            (lo[2], hi[2]) = (-2.0 * r_max, 2.0 * r_max);
        }
        // The linear law: k_n and k_t as given, and the damping γ_n = γ_t that gives
        // restitution e for the effective mass of a particle pair (type 1–1) and of a particle
        // and a wall (type 1–2).
        let linear = match &cfg.contact {
            ContactLaw::Linear(s) => {
                let c = *crate::material::PairTable::new(&cfg.materials).get(0, 0);
                let kn = s.normal_stiffness.expect("checked");
                let m = p.mass.first().copied().unwrap_or(0.0);
                let pp = crate::contact::linear::coefficients(s, &c, kn, 0.5 * m);
                let pw = crate::contact::linear::coefficients(s, &c, kn, m);
                Some((pp, pw))
            }
            ContactLaw::Hertz {} => None,
        };
        let model = if linear.is_some() {
            "hooke/stiffness tangential history"
        } else {
            "hertz tangential history"
        };
        // The linear law's damping is absolute (its γ as given, not times m*). A wall fix takes
        // this setting after its primitive, the pair style after the model.
        let settings = if linear.is_some() {
            " absolute_damping on"
        } else {
            ""
        };
        let wall_type = if linear.is_some() { 2 } else { 1 };
        let block: Vec<String> = (0..3).flat_map(|k| [num(lo[k]), num(hi[k])]).collect();
        let mut commands = vec![
            "units si".to_string(),
            format!("dimension {}", S::DIM),
            "atom_style granular".into(),
            "atom_modify map array".into(),
            if flat {
                "boundary m m p"
            } else {
                "boundary m m m"
            }
            .into(),
            "newton off".into(),
            "communicate single vel yes".into(),
            format!("region domain block {} units box", block.join(" ")),
            format!("create_box {wall_type} domain"),
            format!("neighbor {} bin", num(dem.state.neighbours.skin)),
            "neigh_modify delay 0".into(),
            // A particle leaving the (shrink-wrapped) box is an error, not silently dropped.
            "thermo_modify lost error".into(),
        ];
        // A property of every pair of the `wall_type` types: (particle–particle, particle–wall).
        let pairs = |name: &str, pp: f64, pw: f64| {
            let values = if wall_type == 1 {
                num(pp)
            } else {
                format!("{} {} {} {}", num(pp), num(pw), num(pw), num(pw))
            };
            format!("fix {name} all property/global {name} peratomtypepair {wall_type} {values}")
        };
        match linear {
            Some((pp, pw)) => commands.extend([
                pairs("kn", pp.kn, pw.kn),
                pairs("kt", pp.kt, pw.kt),
                pairs("gamman_abs", pp.gamma_n, pw.gamma_n),
                pairs("gammat_abs", pp.gamma_t, pw.gamma_t),
            ]),
            None => commands.extend([
                format!(
                    "fix youngsModulus all property/global youngsModulus peratomtype {}",
                    num(m.youngs_modulus)
                ),
                format!(
                    "fix poissonsRatio all property/global poissonsRatio peratomtype {}",
                    num(m.poisson_ratio)
                ),
                pairs("coefficientRestitution", m.restitution, m.restitution),
            ]),
        }
        commands.extend([
            pairs("coefficientFriction", m.friction, m.friction),
            format!("pair_style gran model {model}{settings}"),
            "pair_coeff * *".into(),
            format!("timestep {}", num(dem.dt)),
        ]);
        // What a restart does not restore: the settings before the box (`prelude`), and the
        // neighbour, material and contact settings and the time step (`physics`), which
        // LIGGGHTS wants again after `read_restart` (it would silently take Δt = 1e-8 s).
        let physics = commands.split_off(PRELUDE + 2);
        let prelude = commands[..PRELUDE].to_vec();
        for i in 0..p.len() {
            let x = S::to_xyz(p.x[i]).map(num);
            commands.push(format!("create_atoms 1 single {} units box", x.join(" ")));
        }
        let (head, atoms) = commands.split_at(PRELUDE + 2);
        for c in head.iter().chain(&physics).chain(atoms) {
            lib.command(c);
        }
        if lib.natoms() != p.len() {
            return Err(LiggghtsError::Library(format!(
                "{} atoms created for {} particles",
                lib.natoms(),
                p.len()
            )));
        }
        // Radii, masses (ρ × our volume: the sphere's, or the disc's per metre), velocities
        // and spins per atom.
        let mut radius: Vec<f64> = p.radius.clone();
        lib.scatter("radius", 1, &mut radius);
        let mut mass: Vec<f64> = p.mass.clone();
        lib.scatter("rmass", 1, &mut mass);
        let mut density: Vec<f64> = (0..p.len())
            .map(|i| p.mass[i] / S::volume(p.radius[i]))
            .collect();
        lib.scatter("density", 1, &mut density);
        let mut v: Vec<f64> = p.v.iter().flat_map(|v| S::to_xyz(*v)).collect();
        lib.scatter("v", 3, &mut v);
        let mut w: Vec<f64> = p.w.iter().flat_map(|w| S::angular_to_xyz(*w)).collect();
        lib.scatter("omega", 3, &mut w);
        let g = S::to_xyz(dem.gravity);
        let gn = g.iter().map(|c| c * c).sum::<f64>().sqrt();
        let mut tail = Vec::new();
        if gn > 0.0 {
            let d = g.map(|c| num(c / gn));
            tail.push(format!(
                "fix gravity all gravity {} vector {}",
                num(gn),
                d.join(" ")
            ));
        }
        for (k, w) in walls.iter().enumerate() {
            tail.push(format!(
                "fix wall{k} all wall/gran model {model} primitive type {wall_type} {}plane {}{settings}",
                ["x", "y", "z"][w.axis],
                num(w.at)
            ));
        }
        if fluid {
            tail.extend(FLUID_FORCE.iter().map(|c| c.to_string()));
        }
        tail.push("fix integrate all nve/sphere".into());
        if flat {
            // After every fix that sets forces.
            tail.push("fix flat all enforce2d".into());
        }
        for c in &tail {
            lib.command(c);
        }
        if fluid {
            // `fix property/atom` puts its default values into every atom at the first setup:
            // set up once now, so that values written before the first advance stay.
            lib.command("run 0 post no");
        }
        Ok(LiggghtsDem {
            lib,
            dt: dem.dt,
            steps: 0,
            time: 0.0,
            step_dt: dem.dt,
            fresh: true,
            prelude,
            physics,
            forces: tail,
            saved: None,
            fluid,
            walls,
            reach: dem.state.neighbours.skin,
            scratch: Vec::new(),
        })
    }

    /// Sets the fluid force on every particle (in our particle order) for the next advances.
    pub fn set_fluid_forces(&mut self, forces: &[LinearFluidForce]) -> Result<(), LiggghtsError> {
        if !self.fluid {
            return Err(LiggghtsError::Library("set up without fluid forces".into()));
        }
        if forces.len() != self.lib.natoms() {
            return Err(LiggghtsError::Library(format!(
                "{} fluid forces for {} atoms",
                forces.len(),
                self.lib.natoms()
            )));
        }
        self.lib.write_fix_rows("fluid", |i| {
            let (f, u, b) = (&forces[i], forces[i].velocity, forces[i].rest);
            [f.beta, u[0], u[1], u[2], b[0], b[1], b[2]]
        });
        Ok(())
    }

    /// A particle at the plane of a segment beyond the segment's ends touches a wall that the
    /// scene does not have: an error.
    fn check_spans<S: Space>(&self, dem: &Dem<S>) -> Result<(), LiggghtsError> {
        let p = dem.particles();
        for w in &self.walls {
            let Some((along, lo, hi)) = w.span else {
                continue;
            };
            for i in 0..p.len() {
                let x = S::to_xyz(p.x[i]);
                let r = p.radius[i];
                if (x[w.axis] - w.at).abs() < r + self.reach && (x[along] < lo || x[along] > hi) {
                    return Err(LiggghtsError::Library(format!(
                        "particle {} at ({:.4}, {:.4}) m reaches the plane of `{}` beyond the \
                         segment's ends (the LIGGGHTS backend makes each segment an infinite \
                         plane)",
                        p.id[i], x[0], x[1], w.field
                    )));
                }
            }
        }
        Ok(())
    }

    /// Saves the whole state (particles, contact and wall histories, the step count) to the
    /// restart file `path`, for [`LiggghtsDem::restore`].
    pub fn save(&mut self, path: &Path) -> Result<(), LiggghtsError> {
        let file = plain_path(path)?;
        self.lib.command(&format!("write_restart {file}"));
        self.saved = Some((file, self.steps, self.time));
        Ok(())
    }

    /// Puts back the state of the last [`LiggghtsDem::save`]: `clear`, the settings before
    /// the box, `read_restart`, then every physics command again with the same fix ids (so
    /// the fixes find their stored histories). The next advance from here repeats the one
    /// after the save bit for bit.
    pub fn restore(&mut self) -> Result<(), LiggghtsError> {
        let (file, steps, time) = self
            .saved
            .clone()
            .ok_or_else(|| LiggghtsError::Library("restore before any save".into()))?;
        self.lib.command("clear");
        let read = format!("read_restart {file}");
        let commands: Vec<&String> = self
            .prelude
            .iter()
            .chain(std::iter::once(&read))
            .chain(&self.physics)
            .chain(&self.forces)
            .collect();
        for c in commands {
            self.lib.command(c);
        }
        self.steps = steps;
        self.time = time;
        // The physics commands set the time step back to `dt`.
        self.step_dt = self.dt;
        self.fresh = true;
        Ok(())
    }

    /// Advances to time `t` and copies positions, velocities and spins into `dem`, whose time
    /// becomes `t`. The steps are the native solver's `dt`, or as many slightly shorter ones as
    /// end exactly at `t` (a fluid step need not be a multiple of `dt`). Returns the steps run.
    pub fn advance_to<S: Space>(&mut self, dem: &mut Dem<S>, t: f64) -> Result<u64, LiggghtsError> {
        let span = t - self.time;
        let n = if span > 1e-12 * t.abs().max(self.dt) {
            (span / self.dt * (1.0 - 1e-12)).ceil() as u64
        } else {
            0
        };
        if n > 0 {
            let step_dt = span / n as f64;
            let step_dt = if (step_dt - self.dt).abs() <= 1e-12 * self.dt {
                self.dt
            } else {
                step_dt
            };
            if step_dt != self.step_dt {
                self.lib.command(&format!("timestep {}", num(step_dt)));
                self.step_dt = step_dt;
                // `timestep` alone does not reach the integrator: it takes Δt at its `init`,
                // which only a run with `pre yes` calls.
                self.fresh = true;
            }
            // The first run sets up neighbour lists and forces; later ones continue without
            // (a chain of `pre no post no` runs equals one long run, ../shared/FACTS.md).
            let cmd = if self.fresh {
                format!("run {n} post no")
            } else {
                format!("run {n} pre no post no")
            };
            self.lib.command(&cmd);
            self.steps += n;
            self.time = t;
            self.fresh = false;
        }
        if self.lib.natoms() != dem.particles().len() {
            return Err(LiggghtsError::Library(format!(
                "{} atoms left of {} (particles lost from the domain)",
                self.lib.natoms(),
                dem.particles().len()
            )));
        }
        let s = &mut self.scratch;
        let p = &mut dem.state.particles;
        let vector = |c: &[f64]| S::from_slice(&c[..S::DIM]).expect("D components");
        self.lib.gather("x", 3, s);
        for (x, c) in p.x.iter_mut().zip(s.chunks_exact(3)) {
            *x = vector(c);
        }
        self.lib.gather("v", 3, s);
        for (v, c) in p.v.iter_mut().zip(s.chunks_exact(3)) {
            *v = vector(c);
        }
        self.lib.gather("omega", 3, s);
        for (w, c) in p.w.iter_mut().zip(s.chunks_exact(3)) {
            *w = S::angular_from_xyz([c[0], c[1], c[2]]);
        }
        dem.state.t = self.time;
        dem.state.steps = self.steps;
        self.check_spans(dem)?;
        Ok(n)
    }
}
