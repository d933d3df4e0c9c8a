//! What a rank answers for the [`particula_core::host::Host`] that keeps no
//! plan (the distributed plan: `Engine::KEEPS_PLAN` is false for
//! [`crate::Distributed`]): a particle's inverse mass for the kinematic
//! check's error, and the state's mass-weighted sums
//! ([`particula_core::MassSums`]) — both collective calls, every rank
//! making them with the same arguments and returning the same value.

use super::wire::take_u32;
use super::{Dom, Wire};
use crate::domain::constraints::LocalMap;
use glam::DVec3;
use particula_core::{MassSums, Vector};

impl<R: Wire> Dom<R> {
    /// The inverse mass of particle `i` as its owner holds it (in `R`:
    /// exact for f64 states and for masses representable in f32), on every
    /// rank: the owner contributes its bits to a sum over ranks, the others
    /// 0, so the sum is the owner's value exactly.
    pub fn inv_mass(&mut self, i: u32) -> f64 {
        let local = LocalMap::of(&self.user);
        let mine = local.get(i).filter(|&s| self.is_own[s as usize]);
        let mut v = [mine.map_or(0, |s| {
            self.state.inv_mass.get(s as usize).to_f64().to_bits() as i64
        })];
        self.comm.sum(&mut v);
        f64::from_bits(v[0] as u64)
    }

    /// The state's [`MassSums`] with substep `h` and `gravity`: every rank's
    /// own particles (position, displacement, inverse mass, in f64) are
    /// gathered to every rank and added in user order ([`MassSums::add`],
    /// docs/MODEL.md §2.3), so the sums are the serial ones bit for bit
    /// (for the same state and masses) and the same on every rank. The
    /// gathered records are transient (this call's), as a read's.
    pub fn mass_sums(&mut self, h: f64, gravity: DVec3) -> MassSums {
        const REC: usize = 4 + 7 * 8;
        let mut b = Vec::with_capacity(self.user.len() * REC);
        for s in 0..self.user.len() {
            if self.is_own[s] {
                b.extend_from_slice(&self.user[s].to_le_bytes());
                // Positions are held relative to the plan's origin
                // (docs/MODEL.md §7.1).
                let x = self.state.x[s].to_dvec3() + self.state.origin;
                let d = self.state.disp[s].to_dvec3();
                let w = self.state.inv_mass.get(s).to_f64();
                for v in [x.x, x.y, x.z, d.x, d.y, d.z, w] {
                    b.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        let (all, _) = self.comm.all_gather_parts(&b);
        let mut at = vec![u32::MAX; self.particles];
        for (k, r) in all.chunks_exact(REC).enumerate() {
            at[take_u32(r) as usize] = k as u32;
        }
        let mut sums = MassSums::default();
        for &k in &at {
            let r = &all[k as usize * REC + 4..(k as usize + 1) * REC];
            let f = |j: usize| f64::from_le_bytes(r[8 * j..8 * j + 8].try_into().expect("8"));
            let (x, d) = (DVec3::new(f(0), f(1), f(2)), DVec3::new(f(3), f(4), f(5)));
            sums.add(f(6), x, d, h, gravity);
        }
        sums
    }
}
