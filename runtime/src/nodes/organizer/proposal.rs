//! The proposal step: whether the formation in force still does, and when not, what the
//! `Organizer` plug-in proposes instead — searched again for the path's next stretch alone when
//! no formation exerts the whole look-ahead, then for a part of a demand out of every
//! formation's reach, softened when it reaches further than the formation in force, backed off
//! when nothing is found, and judged unable to push at all after a streak of fruitless searches.

use super::context::Context;
use super::demand::Demand;
use super::note::SetupNote;
use crate::search_backoff::{SearchBackoff, SearchProblem};
use geometry::{FeasibleSet, Vec2, Vec3};
use organization::{Decision, FormationEvaluator, FormationParams, Organizer, OrganizerInput};
use safety::StandstillReason;

/// How long the formation may fail the live wrench while pushing before it is replaced, s.
const INFEASIBLE_GRACE: f64 = 2.0;

/// A formation that cannot exert the whole demand is replaced by one that cannot either only when
/// that one exerts at least this much more of it: a re-formation costs the team its push for
/// several seconds, worth it for a fifth more force, not for rounding.
const REACH_GAIN: f64 = 1.2;

/// The parts of an out-of-reach demand the plug-in is asked to search for when its best
/// formation for the whole demand reaches none of it.
const PARTS_SEARCHED: [f64; 2] = [0.5, 0.25];

/// Which constraint of problem (3) a proposal breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Unusable {
    /// (3c): two robots closer than `d_min`.
    TooClose,
    /// (3b): a wrench outside the formation's manipulation space.
    OutOfReach,
    /// The evaluator refused the problem.
    Unevaluable,
}

/// What a search of the plug-in came to.
pub(super) enum Searched {
    /// The same problem found nothing a moment ago: not searched again yet.
    Skipped,
    /// Nothing within reach for long enough: the team cannot push.
    CannotPush(StandstillReason),
    /// The plug-in's decision, softened.
    Decided(Decision),
}

/// The plug-in and what the node remembers of its searches.
pub(super) struct Proposer {
    organizer: Box<dyn Organizer>,
    /// Formation constraints, to judge whether the current formation still works.
    params: FormationParams,
    /// Least time a formation is kept before a merely better one replaces it, s.
    min_hold: Option<f64>,
    /// The robot's allocation reports in a row that its formation cannot produce the wrench.
    infeasible_reports: u32,
    /// Since when the current formation has been unable to produce the live wrench, s.
    infeasible_since: Option<f64>,
    /// When to search again after a search found no formation ([`crate::search_backoff`]).
    search_backoff: SearchBackoff,
    /// The searches that found nothing within reach, to conclude the team cannot push
    /// ([`crate::unpushable`]).
    fruitless: crate::unpushable::FruitlessSearches,
    /// Why the plug-in's last proposal cannot be set up, once said (said again only when it
    /// changes, or after a proposal that can).
    unusable: Option<Unusable>,
    /// How many of the look-ahead wrenches the formation in force is held to (`None`: all of
    /// them). Shorter once a search found no formation for the whole look-ahead but one for
    /// its first stretch ([`Proposer::search`]); whole again once the formation in force
    /// serves it all, or the team changes.
    horizon: Option<usize>,
}

impl Proposer {
    /// Proposes with `organizer` under the constraints `params`, keeping a working formation
    /// for `min_hold` (s; `None`: for good).
    pub fn new(
        organizer: Box<dyn Organizer>,
        params: FormationParams,
        min_hold: Option<f64>,
    ) -> Self {
        Self {
            organizer,
            params,
            min_hold,
            infeasible_reports: 0,
            infeasible_since: None,
            search_backoff: SearchBackoff::default(),
            fruitless: Default::default(),
            unusable: None,
            horizon: None,
        }
    }

    /// Counts the robot's allocation report: `infeasible` when its formation cannot produce the
    /// wrench.
    pub fn allocation_report(&mut self, infeasible: bool) {
        if infeasible {
            self.infeasible_reports += 1;
        } else {
            self.infeasible_reports = 0;
        }
    }

    /// The team changed: what was judged of the old one's formations no longer holds.
    pub fn team_changed(&mut self) {
        self.infeasible_reports = 0;
        self.infeasible_since = None;
        self.fruitless.reset();
        self.horizon = None;
    }

    /// A formation was adopted: the streak of fruitless searches ends, and it has not failed yet.
    pub fn adopted(&mut self) {
        self.fruitless.reset();
        self.infeasible_since = None;
    }

    /// A proposal went to negotiation: the reports were about the formation it replaces.
    pub fn proposed(&mut self) {
        self.infeasible_reports = 0;
    }

    /// The formation the plug-in is to improve on: none when the allocation reported for long
    /// that `current` cannot produce the wrench, so that the plug-in must find a new one.
    pub fn current_for_search<'a>(&self, current: Option<&'a [f64]>) -> Option<&'a [f64]> {
        if self.infeasible_reports > 20 {
            None
        } else {
            current
        }
    }

    /// Judges the formation in force (`current`, adopted at `adopted_at`, s) at `t` (s) against
    /// the demand, with the places in `occupied` (S) kept free: `None` when it is kept, else how
    /// much of the demand it can exert (1: all of it; 0 without a formation).
    #[allow(clippy::too_many_arguments)]
    pub fn judge_in_force(
        &mut self,
        ctx: &Context,
        t: f64,
        current: Option<&[f64]>,
        adopted_at: f64,
        occupied: &[Vec2],
        demand: &Demand,
        pushing: bool,
    ) -> anyhow::Result<Option<f64>> {
        let Some(cur) = current else {
            return Ok(Some(0.0));
        };
        let wrench = demand.planning_wrench(pushing);
        let mut ev =
            FormationEvaluator::new(&ctx.set, self.params.clone())?.with_occupied(occupied);
        let whole = &demand.lookahead[..];
        if self.horizon.is_some() && ev.evaluate(cur, wrench, whole).feasible {
            self.horizon = None;
        }
        let lookahead = &whole[..self.horizon.unwrap_or(whole.len()).min(whole.len())];
        let e = ev.evaluate(cur, wrench, lookahead);
        let reach_in_force = if e.feasible {
            1.0
        } else {
            ev.reach(cur, wrench, lookahead)
        };
        // When the team starts to push, the live wrench still carries what the set-up did to
        // the object (a turn, an offset) and may briefly leave the formation's reach; only
        // an infeasibility that lasts is worth a reorganization. The team plan does not
        // change that (the contacts' transients remain): without this grace every l-circle
        // seed of 20 re-formed 47-71 times and hit the time limit (docs/design-notes.md).
        let passing = match (e.feasible, pushing) {
            (false, true) => {
                let since = *self.infeasible_since.get_or_insert(t);
                t - since < INFEASIBLE_GRACE
            }
            _ => {
                self.infeasible_since = None;
                e.feasible
            }
        };
        if (e.feasible || passing)
            && self.infeasible_reports <= 20
            && (!pushing || self.min_hold.is_none_or(|h| t - adopted_at < h) || !e.feasible)
        {
            return Ok(None);
        }
        tracing::debug!(
            robot = ctx.index,
            feasible = e.feasible,
            margin = e.margin,
            free = e.min_free_distance,
            reports = self.infeasible_reports,
            pushing,
            "re-planning"
        );
        Ok(Some(reach_in_force))
    }

    /// Searches `input`'s problem at `t` (s) unless the same problem (the view's `members`, the
    /// `committed` formation) found nothing a moment ago; `reach_in_force` is what the formation
    /// in force exerts of the demand, `lost` the robots that left (index, centre in S) and
    /// `progress_m` how far the object has come (m), for the verdict that the team cannot push.
    #[allow(clippy::too_many_arguments)]
    pub fn search(
        &mut self,
        ctx: &Context,
        t: f64,
        input: &OrganizerInput<'_>,
        reach_in_force: f64,
        members: &[usize],
        committed: Option<u64>,
        lost: &[(usize, Vec2)],
        progress_m: f64,
        demand: &Demand,
        notes: &mut Vec<SetupNote>,
    ) -> anyhow::Result<Searched> {
        // The same problem that found nothing a moment ago is searched again less and less often.
        let problem = SearchProblem::new(
            input.object_pose_w,
            crate::nodes::team_setup::POSE_QUANTUM,
            members,
            committed,
        );
        if !self.search_backoff.should_search(t, &problem) {
            return Ok(Searched::Skipped);
        }
        let mut decision = self.organizer.organize(input)?;
        self.horizon = None;
        if matches!(&decision, Decision::Propose(p) if !p.feasible)
            && let Some((k, shorter)) = self.for_next_stretch(ctx, input)?
        {
            decision = shorter;
            self.horizon = Some(k);
        }
        // A demand out of every formation's reach (one the team cannot meet whole: a prior that
        // overstates the load, a floor rougher than thought) is not refused: the best proposal
        // is set up when it reaches a part of the demand, and further than the formation in
        // force, and the robots exert that part (control's allocation::reach) — the object is
        // moved slowly, the load estimate learns from it, and an object that withstands the
        // most this team can exert is named too heavy by the control logic.
        // The plug-in searched for the whole demand; when its best reaches none of it (the
        // robots crowd onto the edges that could give the most and stop fitting), it searches
        // again for a half and a quarter of it, and the proposal is judged by what it reaches of
        // the whole.
        let mut ev =
            FormationEvaluator::new(&ctx.set, self.params.clone())?.with_occupied(input.occupied);
        let mut scaled = Vec::new();
        for part in PARTS_SEARCHED {
            let Decision::Propose(p) = &decision else {
                break;
            };
            if p.feasible || ev.reach(&p.positions, input.f_d, input.lookahead) > 0.0 {
                break;
            }
            scaled.clear();
            scaled.extend(input.lookahead.iter().map(|w| w * part));
            let smaller = OrganizerInput {
                f_d: input.f_d * part,
                lookahead: &scaled,
                ..*input
            };
            if let Decision::Propose(mut q) = self.organizer.organize(&smaller)? {
                q.feasible = false;
                decision = Decision::Propose(q);
            }
        }
        if let Decision::Propose(p) = &mut decision
            && !p.feasible
        {
            let reach = ev.reach(&p.positions, input.f_d, input.lookahead);
            if reach > 0.0 && reach > REACH_GAIN * reach_in_force {
                p.feasible = true;
                tracing::debug!(
                    robot = ctx.index,
                    reach,
                    reach_in_force,
                    "softened proposal"
                );
            } else if reach_in_force > 0.0 {
                // No formation reaches further than the one pushing: it keeps pushing.
                decision = Decision::Keep;
            }
        }
        let found = match &decision {
            Decision::Propose(p) => p.feasible,
            // Kept for the next stretch (it serves that whole), or serving all of it.
            Decision::Keep => self.horizon.is_some() || reach_in_force >= 1.0,
        };
        self.search_backoff.searched(t, problem, found);
        // Whether anything of the demand is within reach: the formation in force, or a proposal
        // the softening let through whose robots' bodies do not overlap.
        let reached = reach_in_force > 0.0
            || matches!(&decision, Decision::Propose(p) if p.feasible
                && overlapping_places(&ctx.set, &p.positions, ctx.nav.robot_radius).is_none());
        self.fruitless.searched(t, reached, progress_m);
        if let Some(searched_s) = self.fruitless.verdict(t) {
            let place_taken_by =
                place_taken_by(self.organizer.as_mut(), &ctx.set, &self.params, input, lost)?;
            return Ok(Searched::CannotPush(StandstillReason::CannotPush {
                have: input.robots.len() as u32,
                place_taken_by: place_taken_by.map(|r| r as u32),
                searched_s,
            }));
        }
        if let Decision::Propose(p) = &decision {
            let why = (!p.feasible).then(|| {
                unusable_cause(&ctx.set, &self.params, p, input.f_d, input.lookahead)
                    .unwrap_or_else(|e| {
                        (Unusable::Unevaluable, format!("cannot be evaluated ({e})"))
                    })
            });
            self.note_unusable(why, notes);
        }
        tracing::debug!(robot = ctx.index, ?decision, f_d = ?demand.f_d, "organizer decision");
        Ok(Searched::Decided(decision))
    }

    /// When no formation exerts the demand and the whole look-ahead: the plug-in's formation for
    /// the demand and the look-ahead's first half, then its first wrench (the path's demand at
    /// the control logic's reference), with how many look-ahead wrenches it serves — or the
    /// formation in force, kept, when it serves that stretch already. The look-ahead is there
    /// so that a formation is set up before the path needs it, not a wrench the team must
    /// exert now: with a robot lost below rect-square's bottom edge, no formation of the
    /// three left pushed +x towards the first corner and +y beyond it (the bottom edge's
    /// middle, where +y comes from without a turn, was the lost robot's), every one exerted a
    /// scaled part of both, less than the object's friction, and the team stood 7 cm short of
    /// the corner for minutes; one for the stretch before the corner takes it there, where the
    /// next one is set up. The demand alone is not tried, though the reference leads the
    /// object by up to `max_lead`: with it, two rect-square robot-loss runs that complete
    /// stopped late instead (docs/reliability.md, *Fifteenth round*). `None` when the stretch
    /// has no such formation either (the demand is then softened by scaling, below).
    fn for_next_stretch(
        &mut self,
        ctx: &Context,
        input: &OrganizerInput<'_>,
    ) -> anyhow::Result<Option<(usize, Decision)>> {
        let mut ev =
            FormationEvaluator::new(&ctx.set, self.params.clone())?.with_occupied(input.occupied);
        let mut k = input.lookahead.len() / 2;
        while k >= 1 {
            let shorter = OrganizerInput {
                lookahead: &input.lookahead[..k],
                ..*input
            };
            match self.organizer.organize(&shorter)? {
                Decision::Propose(p) if p.feasible => {
                    return Ok(Some((k, Decision::Propose(p))));
                }
                Decision::Keep
                    if input.current.is_some_and(|cur| {
                        ev.evaluate(cur, input.f_d, shorter.lookahead).feasible
                    }) =>
                {
                    return Ok(Some((k, Decision::Keep)));
                }
                _ => {}
            }
            k /= 2;
        }
        Ok(None)
    }

    /// Says at once, as a set-up note, why the plug-in's proposal cannot be set up (`why`,
    /// `None` for one that can): robots that would stand closer than `d_min` on the edges it
    /// picks, or a wrench the formation cannot exert. Said again only when the cause changes.
    /// A run that never gets further ends with it (the runner's set-up cause).
    fn note_unusable(&mut self, why: Option<(Unusable, String)>, notes: &mut Vec<SetupNote>) {
        let Some((kind, why)) = why else {
            self.unusable = None;
            return;
        };
        if self.unusable == Some(kind) {
            return;
        }
        notes.push(SetupNote::Unusable {
            organizer: self.organizer.name().to_string(),
            why,
        });
        self.unusable = Some(kind);
    }
}

/// The proposal of `decision` worth negotiating: a feasible one whose robots' bodies do not
/// overlap (one that does can never be set up: said at once in `notes`) and whose places are
/// not those of the formation `in_force`.
pub(super) fn to_negotiate(
    ctx: &Context,
    decision: Decision,
    in_force: Option<&[f64]>,
    notes: &mut Vec<SetupNote>,
) -> Option<organization::Proposal> {
    // The plug-in may "improve" on the formation with the same places (its hysteresis judges
    // the cost, not the places): re-negotiating them would only shuffle the robots.
    // Compared with the formation in force, not `current` (which is dropped to make the
    // plug-in search afresh): re-adopting the same places changes nothing but a new digest,
    // which drops the whole team out of Push to re-form in place (rect-square seed 7 did
    // that 70 times in 20 s while its formation could not quite produce the wrench).
    let same_places =
        |p: &organization::Proposal| in_force.is_some_and(|cur| same_positions(cur, &p.positions));
    // A formation whose robots' bodies would overlap at their places can never be set up:
    // say so at once, and bring it to no round.
    let overlap = match &decision {
        Decision::Propose(p) if p.feasible => {
            overlapping_places(&ctx.set, &p.positions, ctx.nav.robot_radius)
        }
        _ => None,
    };
    if let (Some((a, b, d)), Decision::Propose(p)) = (overlap, &decision) {
        notes.push(SetupNote::Overlapping {
            positions: p.positions.to_vec(),
            slots: [a, b],
            distance_m: d,
        });
    }
    match decision {
        Decision::Propose(p) if p.feasible && overlap.is_none() && !same_places(&p) => Some(p),
        _ => None,
    }
}

/// Why proposal `p` cannot be set up, in words: the closest pair against `d_min` (3c), else the
/// wrench out of reach (3b), with the figures.
fn unusable_cause(
    set: &FeasibleSet,
    params: &FormationParams,
    p: &organization::Proposal,
    f_d: Vec3,
    lookahead: &[Vec3],
) -> Result<(Unusable, String), organization::OrganizerError> {
    let mut ev = FormationEvaluator::new(set, params.clone())?;
    let e = ev.evaluate(&p.positions, f_d, lookahead);
    let r = set.params().robot_radius;
    let need = params.d_min - 2.0 * r;
    // A distance that is not a number counts as too close.
    let fits = e.min_free_distance >= need - 1e-9;
    Ok(if !fits {
        (
            Unusable::TooClose,
            format!(
                "puts robots {:.3} m apart (centres), closer than d_min = {:.3} m: {} robots do not fit on the edges it picks",
                e.min_free_distance + 2.0 * r,
                params.d_min,
                p.positions.len()
            ),
        )
    } else {
        (
            Unusable::OutOfReach,
            format!(
                "cannot exert the wrenches the path demands (zonotope margin {:.3} N, at least 0 needed)",
                e.margin
            ),
        )
    })
}

/// Which robot that left the team (`lost`: index, centre in S) takes the place a formation that
/// could push needs: the plug-in searches `input`'s problem as if no robot had left (the whole
/// demand, then the parts the organizer node searches), and of its first proposal that exerts a
/// part of the demand, the lost robot closest to one of its robots, if closer than `d_min`.
/// `None` when even then nothing is within reach (the robots are too few or too weak) or no
/// robot left.
fn place_taken_by(
    organizer: &mut dyn Organizer,
    set: &FeasibleSet,
    params: &FormationParams,
    input: &organization::OrganizerInput<'_>,
    lost: &[(usize, Vec2)],
) -> anyhow::Result<Option<usize>> {
    if lost.is_empty() {
        return Ok(None);
    }
    let mut ev = FormationEvaluator::new(set, params.clone())?;
    let mut scaled = Vec::new();
    for part in std::iter::once(1.0).chain(PARTS_SEARCHED) {
        scaled.clear();
        scaled.extend(input.lookahead.iter().map(|w| w * part));
        let free = organization::OrganizerInput {
            f_d: input.f_d * part,
            lookahead: &scaled,
            current: None,
            occupied: &[],
            ..*input
        };
        let Decision::Propose(p) = organizer.organize(&free)? else {
            continue;
        };
        if ev.reach(&p.positions, input.f_d, input.lookahead) <= 0.0 {
            continue;
        }
        let nearest = lost
            .iter()
            .flat_map(|&(i, c)| {
                p.positions
                    .iter()
                    .map(move |&w| (i, (set.point(w).robot_center - c).norm()))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        return Ok(nearest.and_then(|(i, d)| (d < params.d_min).then_some(i)));
    }
    Ok(None)
}

/// The first two slots of a formation (`positions` on `set`) whose robots would stand closer
/// than two radii (`radius`, m) at their contact places, and that distance: around a concave
/// corner places `d_min` apart along the contact set can put two bodies into each other.
fn overlapping_places(
    set: &FeasibleSet,
    positions: &[f64],
    radius: f64,
) -> Option<(usize, usize, f64)> {
    let centres: Vec<Vec2> = positions
        .iter()
        .map(|w| set.point(*w).robot_center)
        .collect();
    (0..centres.len())
        .flat_map(|a| (a + 1..centres.len()).map(move |b| (a, b)))
        .map(|(a, b)| (a, b, (centres[a] - centres[b]).norm()))
        .find(|(_, _, d)| *d < 2.0 * radius)
}

/// Two formations with the same contact places (in any slot order), within 1 cm of arc length
/// (a robot slides that far along its edge without a re-formation).
fn same_positions(a: &[f64], b: &[f64]) -> bool {
    let sorted = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        v
    };
    a.len() == b.len()
        && sorted(a)
            .iter()
            .zip(sorted(b))
            .all(|(x, y)| (x - y).abs() < 0.01)
}

#[cfg(test)]
mod tests {
    use super::*;
    use comms::Bus;
    use control::robot::Mode;
    use geometry::{ContactParams, Polygon, Pose2};
    use organization::{ForceBasedConfig, ForceBasedOrganizer, KnownRobot};

    /// rect-square's object (560 × 320 mm) with the place below the middle of its bottom edge
    /// taken (a robot that left stands there), three robots of 2 N, asked to push +x now and
    /// +y after a corner (the look-ahead's last two wrenches). Only the bottom edge pushes +y,
    /// and every place on it is within `d_min` of the taken one: no formation serves the whole
    /// look-ahead, while one on the left edge pushes +x.
    #[test]
    fn a_formation_for_the_next_stretch_is_set_up_when_none_serves_the_whole_look_ahead() {
        let shape = Polygon::rectangle(0.56, 0.32).unwrap();
        let set = FeasibleSet::new(&shape, &ContactParams::default()).unwrap();
        let params = FormationParams {
            f_max: 2.0,
            ..FormationParams::default()
        };
        let config = ForceBasedConfig {
            problem: params.clone(),
            ..ForceBasedConfig::default()
        };
        let organizer = Box::new(ForceBasedOrganizer::new(config, 0).unwrap());
        let mut proposer = Proposer::new(organizer, params.clone(), None);
        let ctx = Context {
            index: 0,
            set: set.clone(),
            shape,
            nav: Default::default(),
        };
        let network = comms::inproc::InProcessNetwork::perfect();
        let mut demand = Demand::new(
            network
                .endpoint(0)
                .subscribe(crate::channels::WRENCH)
                .unwrap(),
        );
        let (push_x, push_y) = (Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0));
        demand.f_d = push_x;
        demand.lookahead = vec![push_x, push_x, push_y, push_y];
        let occupied = [Vec2::new(0.0, -0.325)];
        let robots: Vec<KnownRobot> = (0..3)
            .map(|i| KnownRobot {
                id: i,
                pose_w: Pose2::new(-1.0 + i as f64, -1.0, 0.0),
                mode: Mode::Navigate,
            })
            .collect();
        let input = OrganizerInput {
            set: &set,
            object_pose_w: Pose2::new(0.0, 0.0, 0.0),
            f_d: demand.f_d,
            lookahead: &demand.lookahead,
            robots: &robots,
            current: None,
            occupied: &occupied,
        };
        let mut notes = Vec::new();
        let searched = proposer
            .search(
                &ctx,
                10.0,
                &input,
                0.0,
                &[0, 1, 2],
                None,
                &[],
                0.0,
                &demand,
                &mut notes,
            )
            .unwrap();
        let Searched::Decided(Decision::Propose(p)) = searched else {
            panic!("no proposal");
        };
        // Judged independently: it serves the demand and the look-ahead's first half, not all.
        let mut truth = FormationEvaluator::new(&set, params)
            .unwrap()
            .with_occupied(&occupied);
        assert!(p.feasible);
        assert!(
            truth
                .evaluate(&p.positions, push_x, &demand.lookahead[..2])
                .feasible
        );
        assert!(
            !truth
                .evaluate(&p.positions, push_x, &demand.lookahead)
                .feasible
        );
        // Set up, it is held to that stretch while pushing, not replaced for the whole look-ahead.
        let judged = |proposer: &mut Proposer, demand: &Demand, t: f64| {
            proposer
                .judge_in_force(&ctx, t, Some(&p.positions), 10.0, &occupied, demand, true)
                .unwrap()
        };
        assert_eq!(judged(&mut proposer, &demand, 11.0), None);
        assert_eq!(
            judged(&mut proposer, &demand, 11.0 + 2.0 * INFEASIBLE_GRACE),
            None
        );
        // Once it serves the whole look-ahead (the corner out of it) it is held to all of it again:
        // the corner coming back into the look-ahead is a reason to re-plan (after the grace a
        // pushing team has for a wrench out of reach).
        demand.lookahead = vec![push_x; 4];
        assert_eq!(judged(&mut proposer, &demand, 16.0), None);
        demand.lookahead = vec![push_x, push_x, push_y, push_y];
        assert_eq!(judged(&mut proposer, &demand, 17.0), None);
        assert!(judged(&mut proposer, &demand, 17.0 + INFEASIBLE_GRACE).is_some());
    }

    /// An L: the lower arm 2 m × 1 m, the upper 1 m × 1 m; the concave corner at (1, 1).
    fn l_set() -> FeasibleSet {
        let l = Polygon::new(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(2.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 2.0),
            Vec2::new(0.0, 2.0),
        ])
        .unwrap();
        FeasibleSet::new(&l, &ContactParams::default()).unwrap()
    }

    #[test]
    fn two_robots_in_a_concave_corner_cannot_both_stand_there() {
        let set = l_set();
        let r = ContactParams::default().robot_radius;
        // The feasible places closest to the corner on its two edges: outside the L, next to it.
        let near = |p: Vec2| set.closest(p).unwrap().w;
        let (a, b) = (near(Vec2::new(1.1, 1.2)), near(Vec2::new(1.2, 1.1)));
        let (_, _, d) = overlapping_places(&set, &[0.3, a, b], r).expect("bodies overlap");
        assert!(d < 2.0 * r);
        // Far apart on the outer edges, they fit.
        let (c, e) = (near(Vec2::new(1.0, -0.2)), near(Vec2::new(-0.2, 1.0)));
        assert_eq!(overlapping_places(&set, &[c, e, a], r), None);
    }
}
