//! The last force allocation a robot solved, kept to answer the same question again: the control
//! logic sends a new desired wrench at 10 Hz and the tick runs at 100 Hz, so nine ticks in ten
//! ask the allocation QP exactly what the tick before asked (same grasp map, wrench, limits and
//! setpoint). Its cost grows with the team (about N² per solve, docs/performance.md), so the
//! answer is reused, never a near one: every input is compared bit for bit, and a NaN never
//! equals itself, so a broken input always goes to the solver and gets its error.

use crate::allocation::{AllocationProblem, AllocationStatus, MAX_ROBOTS};
use geometry::Vec3;

/// The inputs and status of the last allocation that succeeded (its forces stay where the
/// caller wrote them).
#[derive(Debug, Clone)]
pub(crate) struct LastAllocation {
    grasp: [Vec3; MAX_ROBOTS],
    f_max: [f64; MAX_ROBOTS],
    n: usize,
    f_d: Vec3,
    f_set: f64,
    status: Option<AllocationStatus>,
}

impl Default for LastAllocation {
    fn default() -> Self {
        Self {
            grasp: [Vec3::zeros(); MAX_ROBOTS],
            f_max: [0.0; MAX_ROBOTS],
            n: 0,
            f_d: Vec3::zeros(),
            f_set: 0.0,
            status: None,
        }
    }
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() && !a.is_nan()
}

fn same_vec(a: &Vec3, b: &Vec3) -> bool {
    a.iter().zip(b.iter()).all(|(x, y)| same(*x, *y))
}

impl LastAllocation {
    /// The status of the last allocation if `problem` with setpoint `f_set` is exactly its
    /// question; `None` when anything differs (or nothing was solved yet).
    pub(crate) fn answer(
        &self,
        problem: &AllocationProblem<'_>,
        f_set: f64,
    ) -> Option<AllocationStatus> {
        let status = self.status?;
        let n = problem.grasp.len();
        let asked = n == self.n
            && problem.f_max.len() == n
            && same(f_set, self.f_set)
            && same_vec(&problem.f_d, &self.f_d)
            && problem
                .grasp
                .iter()
                .zip(&self.grasp[..n])
                .all(|(a, b)| same_vec(a, b))
            && problem
                .f_max
                .iter()
                .zip(&self.f_max[..n])
                .all(|(a, b)| same(*a, *b));
        asked.then_some(status)
    }

    /// Remembers `problem` and its `status` (a problem over the capacity is not remembered).
    pub(crate) fn store(
        &mut self,
        problem: &AllocationProblem<'_>,
        f_set: f64,
        status: AllocationStatus,
    ) {
        let n = problem.grasp.len();
        if n > MAX_ROBOTS || problem.f_max.len() != n {
            self.forget();
            return;
        }
        self.grasp[..n].copy_from_slice(problem.grasp);
        self.f_max[..n].copy_from_slice(problem.f_max);
        self.n = n;
        self.f_d = problem.f_d;
        self.f_set = f_set;
        self.status = Some(status);
    }

    /// Nothing to reuse (the last solve failed).
    pub(crate) fn forget(&mut self) {
        self.status = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem<'a>(grasp: &'a [Vec3], f_max: &'a [f64], f_d: Vec3) -> AllocationProblem<'a> {
        AllocationProblem { grasp, f_d, f_max }
    }

    #[test]
    fn only_the_exact_same_question_is_answered() {
        let grasp = [Vec3::new(1.0, 0.0, 0.1), Vec3::new(0.0, 1.0, -0.1)];
        let f_max = [5.0, 5.0];
        let f_d = Vec3::new(1.0, 0.5, 0.0);
        let mut last = LastAllocation::default();
        assert_eq!(last.answer(&problem(&grasp, &f_max, f_d), 0.2), None);
        last.store(
            &problem(&grasp, &f_max, f_d),
            0.2,
            AllocationStatus::Optimal,
        );
        assert_eq!(
            last.answer(&problem(&grasp, &f_max, f_d), 0.2),
            Some(AllocationStatus::Optimal)
        );
        // Any input a bit off is a new question.
        let nudged = Vec3::new(1.0, 0.5, f64::from_bits(1));
        assert_eq!(last.answer(&problem(&grasp, &f_max, nudged), 0.2), None);
        assert_eq!(last.answer(&problem(&grasp, &f_max, f_d), 0.2000001), None);
        assert_eq!(last.answer(&problem(&grasp, &[5.0, 4.0], f_d), 0.2), None);
        assert_eq!(
            last.answer(&problem(&grasp[..1], &f_max[..1], f_d), 0.2),
            None
        );
        let moved = [grasp[0], Vec3::new(0.0, 1.0, -0.2)];
        assert_eq!(last.answer(&problem(&moved, &f_max, f_d), 0.2), None);
        last.forget();
        assert_eq!(last.answer(&problem(&grasp, &f_max, f_d), 0.2), None);
    }

    #[test]
    fn a_nan_is_never_the_same_question() {
        let grasp = [Vec3::new(1.0, 0.0, 0.1)];
        let f_d = Vec3::new(f64::NAN, 0.0, 0.0);
        let mut last = LastAllocation::default();
        last.store(
            &problem(&grasp, &[5.0], f_d),
            0.2,
            AllocationStatus::Optimal,
        );
        assert_eq!(last.answer(&problem(&grasp, &[5.0], f_d), 0.2), None);
    }
}
