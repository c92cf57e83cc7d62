use fluid::config::{FluidConfig, WallConfig};
use fluid::FluidSolver;

fn tank(h: f64, depth: f64) -> (FluidConfig, Vec<WallConfig>) {
    let cfg: FluidConfig = toml::from_str(&format!(
        r#"
density = 1000.0
viscosity = 1e-3
bulk_modulus = 2.2e9
spacing = {h}
regions = [{{ rectangle = {{ min = [0.0, 0.0], max = [1.0, {depth}] }} }}]
[solver]
dt_max = 0.01
"#
    ))
    .unwrap();
    let walls = vec![WallConfig {
        polyline: vec![[0.0, 1.5], [0.0, 0.0], [1.0, 0.0], [1.0, 1.5]],
        velocity: [0.0, 0.0],
    }];
    (cfg, walls)
}

#[test]
#[ignore]
fn smoke_hydrostatic() {
    let (cfg, walls) = tank(0.05, 1.0);
    let mut s = FluidSolver::new(cfg, &walls, [0.0, -9.81]).unwrap();
    let v0 = s.volume();
    println!("nodes {} elements {} surface {} vol {}", s.nodes.len(), s.mesh.elements.len(), s.mesh.free_surface.len(), v0);
    for k in 0..200 {
        let r = s.step(1.0).unwrap();
        if k % 20 == 0 {
            let vmax = s.nodes.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
            let pmin = s.nodes.p.iter().cloned().fold(0.0, f64::min);
            let (im, _) = s.nodes.v.iter().enumerate().fold((0, 0.0), |acc, (i, v)| if v.norm() > acc.1 { (i, v.norm()) } else { acc });
            println!("argmax at {:?} p {}", s.nodes.x[im], s.nodes.p[im]);
            println!("t {:.3} dt {:.4} it {} conv {} vol {:.6} vmax {:.3e} pmin {:.2} rej {} {:?}", r.t, r.dt, r.iterations, r.converged, r.volume / v0 - 1.0, vmax, pmin, r.rejected, r.changes);
        }
    }
}

#[test]
#[ignore]
fn smoke_dam_break() {
    let a = 0.146;
    let n: f64 = std::env::var("N").map(|s| s.parse().unwrap()).unwrap_or(20.0);
    let theta: f64 = std::env::var("THETA").map(|s| s.parse().unwrap()).unwrap_or(1.0);
    let h = a / n;
    let cfg: FluidConfig = toml::from_str(&format!(
        r#"
density = 1000.0
viscosity = 1e-3
bulk_modulus = 2.2e9
spacing = {h}
regions = [{{ rectangle = {{ min = [0.0, 0.0], max = [{a}, {}] }} }}]
[solver]
dt_max = 0.005
theta = {theta}
"#, 2.0 * a
    ))
    .unwrap();
    let walls = vec![WallConfig {
        polyline: vec![[0.0, 3.0 * a], [0.0, 0.0], [4.0 * a, 0.0], [4.0 * a, 3.0 * a]],
        velocity: [0.0, 0.0],
    }];
    let mut s = FluidSolver::new(cfg, &walls, [0.0, -9.81]).unwrap();
    let v0 = s.volume();
    let t0 = std::time::Instant::now();
    let mut its = vec![];
    let mut maxjump: f64 = 0.0;
    let mut k = 0;
    while s.t < 0.4 {
        let r = s.step(0.4 - s.t + 1e-12).unwrap();
        its.push(r.iterations);
        maxjump = maxjump.max(((r.volume_after_remesh - r.volume_before_remesh) / v0).abs());
        k += 1;
        if k % 20 == 0 {
            let front = (0..s.nodes.len()).filter(|&i| s.nodes.is_fluid(i) && s.mesh.in_mesh[i]).map(|i| s.nodes.x[i].x).fold(0.0, f64::max);
            println!("t {:.3} T {:.2} Z {:.3} dt {:.2e} it {} conv {} vol {:+.5} jump {:.2e} rej {} iso {} nodes {} {:?}", r.t, r.t * (2.0 * 9.81 / a as f64).sqrt(), front / a, r.dt, r.iterations, r.converged, r.volume / v0 - 1.0, maxjump, r.rejected, r.isolated, s.nodes.len(), r.changes);
        }
    }
    its.sort();
    println!("steps {} median it {} max {} wall {:.2}s {:?}", its.len(), its[its.len() / 2], its.last().unwrap(), t0.elapsed().as_secs_f64(), s.times);
}
