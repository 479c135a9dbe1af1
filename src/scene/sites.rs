//! Where a scene's particles sit: the spacing, and the lattice the domain fits
//! (`lattice.rs`, `sampling/`).

use super::Scene;
use crate::lattice::{Crystal, Lattice};

impl Scene {
    /// Lattice spacing d = 2r (m).
    pub fn spacing(&self) -> f64 {
        2.0 * self.physics.particle_radius
    }

    /// The BCC crystal fitted to the domain, where the scene asks for one: every fluid and
    /// wall sample is one of its sites.
    pub fn crystal(&self) -> Option<Crystal> {
        (self.physics.lattice == Lattice::Bcc)
            .then(|| Crystal::fitted(self.domain.min, self.domain.max, self.spacing()))
    }

    /// The simple cubic lattice's steps where the domain stretches it
    /// (`lattice::cubic_steps`): the fluid then lies on the walls' lattice. `None` on the BCC
    /// crystal, which fits itself.
    pub fn cubic_steps(&self) -> Option<[f64; 3]> {
        if self.physics.lattice != Lattice::Cubic {
            return None;
        }
        crate::lattice::cubic_steps(self.domain.min, self.domain.max, self.spacing())
    }
}
