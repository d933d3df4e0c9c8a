//! The restitution stage on one rank (docs/MODEL.md §3.3): core's
//! order-free gather ([`Restitution::run_with`]) over the own runs of the
//! local state. A ghost's change is its owner's to make; a ghost supplies
//! its current position, its relaxed displacement (refreshed before the
//! stage) and its predicted displacement. The predicted displacements are
//! the displacements right after the decomposition (integration has run,
//! no projection yet), when every ghost record carries its owner's `d`
//! (`ghost_disp`), so no field is added to the records.

use super::Dom;
use super::Wire;
use crate::threads::Runs;
use particula_core::restitution::Restitution;
use particula_core::{Plan, Stage, Stages, Vector};

/// The stage's data on a rank: core's buffers (sized by the local slots
/// at each substep) and whether the degraded twin is on.
pub(super) struct RankRestitution<R: Wire> {
    stage: Restitution<R>,
    degrade: bool,
}

impl<R: Wire> RankRestitution<R> {
    /// The stage of `plan` (`None` without [`Stage::Restitution`]).
    pub(super) fn new(plan: &Plan) -> Option<Self> {
        let mut stage = Restitution::new(plan)?;
        // Sized by the local slots at each substep, not the whole scene.
        stage.predicted = Vec::new();
        Some(RankRestitution {
            stage,
            degrade: std::env::var_os(crate::DEGRADE_GHOST_PREDICTED).is_some(),
        })
    }

    /// Bytes held.
    pub(super) fn bytes(&self) -> usize {
        self.stage.bytes()
    }
}

/// Whether the ghosts must carry their displacements besides what
/// friction needs (docs/MODEL.md §3.2): the restitution of contacts reads
/// the partners' relaxed and predicted normal displacements (§3.3).
pub(super) fn ghosts_need_disp(stages: Stages) -> bool {
    stages.has(Stage::Restitution) && stages.has(Stage::Contacts)
}

impl<R: Wire> Dom<R> {
    /// Records the predicted displacements of every local slot, right
    /// after the decomposition (own and ghosts in their final slots).
    pub(super) fn save_predicted(&mut self) {
        let Some(r) = self.restitution.as_mut() else {
            return;
        };
        r.stage.save(&self.state.disp);
        if r.degrade {
            for (p, &own) in r.stage.predicted.iter_mut().zip(&self.is_own) {
                if !own {
                    *p = R::V::ZERO;
                }
            }
        }
    }

    /// The stage: the ghosts refreshed (positions and displacements), then
    /// core's stage over the own runs on the rank's threads.
    pub(super) fn restitution(&mut self) {
        if self.restitution.is_none() {
            return;
        }
        self.refresh();
        let r = self.restitution.as_mut().expect("checked");
        let runs = Runs {
            runs: &self.kind_runs,
            pool: &self.pool,
        };
        r.stage.run_with(
            &runs,
            self.grid.as_ref(),
            &mut self.state,
            &self.model,
            Some(self.user.as_slice()),
        );
        self.ghosts_stale = true;
    }
}
