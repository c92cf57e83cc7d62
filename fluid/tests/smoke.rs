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
    let fs: bool = std::env::var("FS").map(|s| s == "1").unwrap_or(false);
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
free_surface_terms = {fs}
{remesh}
"#, 2.0 * a, remesh = std::env::var("REMESH").unwrap_or_default().replace(';', "\n")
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
    let (mut remesh_sum, mut solve_sum) = (0.0, 0.0);
    let mut gain = [[0.0f64; 4]; 4];
    let mut skipped = 0;
    let mut dump: Vec<String> = vec!["t,x,y,area,walls".into()];
    let t_end: f64 = std::env::var("TEND").map(|s| s.parse().unwrap()).unwrap_or(0.4);
    while s.t < t_end {
        let key = |x: &[nalgebra::Vector2<f64>], e: &[u32; 3]| { let mut k = e.map(|i| (x[i as usize].x.to_bits(), x[i as usize].y.to_bits())); k.sort(); k };
        let old_keys: std::collections::HashMap<_, f64> = s.mesh.elements.iter().map(|e| (key(&s.nodes.x, e), fluid::mesh::signed_area(&s.nodes.x, e))).collect();
        let old_x = s.nodes.x.clone();
        let old_fluid: Vec<bool> = (0..s.nodes.len()).map(|i| s.nodes.is_fluid(i)).collect();
        let old_elems = s.mesh.elements.clone();
        let old_mesh = s.mesh.clone();
        let old_n = s.nodes.len();
        let r = s.step(t_end - s.t + 1e-12).unwrap();
        {
            let x0 = s.positions_at_step_start();
            let new_keys: std::collections::HashMap<_, f64> = s.mesh.elements.iter().map(|e| (key(x0, e), fluid::mesh::signed_area(x0, e))).collect();
            for e in &s.mesh.elements { let k = key(x0, e); if !old_keys.contains_key(&k) { let c = (x0[e[0] as usize] + x0[e[1] as usize] + x0[e[2] as usize]) / 3.0; let nw = e.iter().filter(|&&i| !s.nodes.is_fluid(i as usize)).count(); dump.push(format!("{},{},{},{},{}", s.t, c.x, c.y, new_keys[&k], nw)); } }
            for e in &old_elems { let k = key(&old_x, e); if !new_keys.contains_key(&k) { let c = (old_x[e[0] as usize] + old_x[e[1] as usize] + old_x[e[2] as usize]) / 3.0; let nw = e.iter().filter(|&&i| !old_fluid[i as usize]).count(); dump.push(format!("{},{},{},{},{}", s.t, c.x, c.y, -old_keys[&k], nw)); } }
        }
        if s.nodes.len() == old_n && r.changes.inserted + r.changes.removed_close + r.changes.removed_wall == 0 {
            use std::collections::HashSet;
            let a: HashSet<[u32; 3]> = old_mesh.elements.iter().copied().collect();
            let b: HashSet<[u32; 3]> = s.mesh.elements.iter().copied().collect();
            for e in b.difference(&a) {
                let nw = e.iter().filter(|&&i| !s.nodes.is_fluid(i as usize)).count();
                let ns = e.iter().filter(|&&i| s.mesh.on_surface[i as usize]).count();
                gain[nw][ns] += fluid::mesh::signed_area(&s.nodes.x, e);
            }
            for e in a.difference(&b) {
                let nw = e.iter().filter(|&&i| !s.nodes.is_fluid(i as usize)).count();
                let ns = e.iter().filter(|&&i| old_mesh.on_surface[i as usize]).count();
                gain[nw][ns] -= fluid::mesh::signed_area(&s.nodes.x, e);
            }
        } else { skipped += 1; }
        its.push(r.iterations);
        remesh_sum += r.volume_after_remesh - r.volume_before_remesh;
        solve_sum += r.volume - r.volume_after_remesh;
        maxjump = maxjump.max(((r.volume_after_remesh - r.volume_before_remesh) / v0).abs());
        k += 1;
        if k % 20 == 0 {
            let front = (0..s.nodes.len()).filter(|&i| s.nodes.is_fluid(i) && s.mesh.in_mesh[i]).map(|i| s.nodes.x[i].x).fold(0.0, f64::max);
            println!("remesh {:+.5} solve {:+.5}", remesh_sum / v0, solve_sum / v0);
            println!("t {:.3} T {:.2} Z {:.3} dt {:.2e} it {} conv {} vol {:+.5} jump {:.2e} rej {} iso {} nodes {} {:?}", r.t, r.t * (2.0 * 9.81 / a as f64).sqrt(), front / a, r.dt, r.iterations, r.converged, r.volume / v0 - 1.0, maxjump, r.rejected, r.isolated, s.nodes.len(), r.changes);
        }
    }
    its.sort();
    println!("skipped {skipped}");
    std::fs::write("/tmp/flips.csv", dump.join("\n")).unwrap();
    for nw in 0..3 { println!("walls {nw}: {:?}", gain[nw].map(|g| format!("{:+.5}", g / v0))); }
    println!("steps {} median it {} max {} wall {:.2}s {:?}", its.len(), its[its.len() / 2], its.last().unwrap(), t0.elapsed().as_secs_f64(), s.times);
}
