//! Contacts: the touch counts of the last step.

use super::*;

impl World {
    /// Counts real contacts of the robot with the world outside it (table, torso, object) and
    /// the object's contacts: only manifold points within `physics.contact_distance_m`,
    /// never Rapier's speculative ones. Scans only the pairs of the few external colliders.
    pub fn contacts(&self) -> ContactReadings {
        let mut r = ContactReadings::default();
        let thr = self.cfg.physics.contact_distance_m;
        let lay = &self.layout;
        let np = &self.sets.narrow_phase;
        let touch = |c: ColliderHandle| {
            let slot = c.0.into_raw_parts().0 as usize;
            lay.touch_of_collider.get(slot).copied().unwrap_or(NOT_ROBOT)
        };
        let externals = [Some(lay.table), lay.torso, Some(lay.object_collider)];
        for (k, ext) in externals.iter().enumerate() {
            let Some(ext) = *ext else { continue };
            for pair in np.contact_pairs_with(ext) {
                let other = if pair.collider1 == ext { pair.collider2 } else { pair.collider1 };
                let mut n = 0u32;
                for m in pair.manifolds() {
                    for p in &m.points {
                        if p.dist <= thr {
                            n += 1;
                            r.max_penetration_m = r.max_penetration_m.max(-p.dist);
                        }
                    }
                }
                if n == 0 {
                    continue;
                }
                let g = touch(other);
                if g != NOT_ROBOT {
                    r.counts[g as usize] += n;
                    if k == 0 {
                        r.table_counts[g as usize] += n;
                    }
                    if k == 2 {
                        r.object_counts[g as usize] += n;
                        r.object_hand = true;
                    }
                } else if k == 0 && other == lay.object_collider {
                    r.object_table = true;
                }
            }
        }
        r
    }
}
