use particula_core::{Backend, Precision, Scene};
use particula_cpu::CpuBackend;
use glam::DVec3;
fn main() {
    // reuse the scenario's scene through the public scenario list
    let sc = particula_conformance::scenarios::by_name("bead_circle").unwrap();
    for prec in [Precision::F32, Precision::F64] {
        let mut s: Scene = (sc.scene)();
        s.solver.precision = prec;
        let plan = s.validate().unwrap();
        let mut b = CpuBackend::new(&plan).unwrap();
        let mut x = vec![DVec3::ZERO; 1];
        b.step(120).unwrap(); b.read_positions(&mut x).unwrap();
        let r = particula_conformance::scenarios::bead_circle_reference(s.particles.positions[0], DVec3::new(0.0,0.0,2.0), s.forces.gravity, s.solver.h(), 960);
        println!("{prec:?} {:?} ref dist {:e}", x[0], x[0].distance(r));
    }
}
#[allow(dead_code)]
fn unused() {}
