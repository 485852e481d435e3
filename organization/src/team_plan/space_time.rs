//! One robot's space-time A* over (grid cell, time step) against the reservations of the robots
//! planned before it ([`Search`]), with the static distance field that is its heuristic
//! ([`distance_field`]) and the per-step sample of the reservations that lets a move far from
//! every reserved robot pass without the exact test ([`Table`]).

use super::{
    Blocked, Reservation, SEPARATION_SLACK, TeamPlanConfig, path_length, timed_leg,
    trajectory_conflict_free,
};
use crate::navigation::{GridEnds, MOVES, NavConfig, OccupancyGrid, cell_centre, neighbour};
use geometry::Vec2;
use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashSet};
use std::hash::{BuildHasherDefault, Hasher};

/// Static distances from every cell to one goal cell over free cells: in moves (a diagonal is
/// one move, as it is one time step) and in metres (∞ / `u32::MAX`: cut off).
#[derive(Clone)]
pub(super) struct Field {
    steps: Vec<u32>,
    metres: Vec<f64>,
}

pub(super) fn distance_field(config: &NavConfig, grid: &OccupancyGrid, goal: usize) -> Field {
    let (nx, ny) = grid.size();
    let mut steps = vec![u32::MAX; nx * ny];
    let mut queue = std::collections::VecDeque::from([goal]);
    steps[goal] = 0;
    while let Some(c) = queue.pop_front() {
        for (dx, dy, _) in MOVES {
            if let Some(j) = neighbour(grid, c, dx, dy)
                && steps[j] == u32::MAX
            {
                steps[j] = steps[c] + 1;
                queue.push_back(j);
            }
        }
    }
    let mut metres = vec![f64::INFINITY; nx * ny];
    let mut open = BinaryHeap::new();
    metres[goal] = 0.0;
    open.push(Entry {
        f: 0.0,
        g: 0.0,
        node: goal,
    });
    while let Some(Entry { g, node, .. }) = open.pop() {
        if g > metres[node] {
            continue;
        }
        for (dx, dy, len) in MOVES {
            if let Some(j) = neighbour(grid, node, dx, dy) {
                let gj = g + len * config.resolution;
                if gj < metres[j] {
                    metres[j] = gj;
                    open.push(Entry {
                        f: gj,
                        g: gj,
                        node: j,
                    });
                }
            }
        }
    }
    Field { steps, metres }
}

/// An open-list entry: min-heap on `f`, ties by larger `g` (deeper first), then smaller node.
#[derive(PartialEq)]
struct Entry {
    f: f64,
    g: f64,
    node: usize,
}
impl Eq for Entry {}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .f
            .total_cmp(&self.f)
            .then(self.g.total_cmp(&other.g))
            .then(other.node.cmp(&self.node))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The reservations sampled at every time step, so that a move far from a reserved robot is
/// passed without the exact test: within one step each of the two moves at most `reach`
/// (a diagonal cell at the top speed), so a pair farther apart than its separation plus twice
/// that at the step's start cannot meet during it.
struct Table<'r> {
    reservations: &'r [Reservation<'r>],
    /// `at[tick][r]`: reservation r's position at that step (the last row holds for later).
    at: Vec<Vec<Vec2>>,
    reach: f64,
}

impl<'r> Table<'r> {
    fn new(reservations: &'r [Reservation<'r>], dt: f64, still: usize, reach: f64) -> Self {
        let at = (0..=still)
            .map(|k| {
                reservations
                    .iter()
                    .map(|r| r.trajectory.sample(k as f64 * dt))
                    .collect()
            })
            .collect();
        Self {
            reservations,
            at,
            reach,
        }
    }

    /// Whether moving from `a` at `ta` (step `tick`) to `b` at `tb` keeps every separation.
    fn clear(&self, tick: usize, a: Vec2, ta: f64, b: Vec2, tb: f64) -> bool {
        let row = &self.at[tick.min(self.at.len() - 1)];
        self.reservations.iter().zip(row).all(|(r, q)| {
            (a - q).norm() >= r.separation + 2.0 * self.reach
                || r.trajectory.closest_approach(a, ta, b, tb) >= r.separation - SEPARATION_SLACK
        })
    }
}

/// A multiplicative hash of one `u64` key (the closed set's): the set is only queried, never
/// iterated, so its hasher decides the speed, never the result.
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

/// Where a search state is: at the (possibly off-grid) start, in a grid cell, or arrived.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Place {
    Start,
    Cell(usize),
    Goal,
}

#[derive(Debug, Clone, Copy)]
struct State {
    place: Place,
    tick: usize,
    parent: usize,
}

/// One robot's space-time A* against the reservations.
pub(super) struct Search<'a> {
    pub(super) nav: &'a NavConfig,
    pub(super) config: &'a TeamPlanConfig,
    pub(super) grid: &'a OccupancyGrid,
    pub(super) ends: &'a GridEnds,
    pub(super) distance: &'a Field,
    pub(super) reservations: &'a [Reservation<'a>],
    /// Earliest time the goal is clear of every reservation for good, s.
    pub(super) free_after: f64,
    /// Expansions this search may make (`max_expansions`, or what is left of the plan's).
    pub(super) limit: usize,
}

impl Search<'_> {
    fn centre(&self, cell: usize) -> Vec2 {
        let (nx, _) = self.grid.size();
        cell_centre(self.nav, cell % nx, cell / nx)
    }

    /// Time step: a diagonal step at the top speed, s.
    fn dt(&self) -> f64 {
        self.nav.resolution * std::f64::consts::SQRT_2 / self.config.speed
    }

    /// The lead from the start into its cell, and the tail from the goal's cell to the goal.
    fn legs(&self) -> (Vec<Vec2>, Vec<Vec2>) {
        let mut lead = self.ends.lead.clone();
        lead.push(self.centre(self.ends.start_cell));
        let mut tail = vec![self.centre(self.ends.goal_cell)];
        tail.extend_from_slice(&self.ends.tail);
        (lead, tail)
    }

    /// Steps a leg takes at the top speed (at least one).
    fn leg_ticks(&self, leg: &[Vec2]) -> usize {
        let steps = path_length(leg) / (self.config.speed * self.dt());
        (steps.ceil() as usize).max(1)
    }

    /// The way, or why there is none; and the expansions it took.
    pub(super) fn run(&self) -> (Result<Vec<(Vec2, f64)>, Blocked>, usize) {
        let dt = self.dt();
        let res = self.nav.resolution;
        let (lead, tail) = self.legs();
        let (lead_ticks, tail_ticks) = (self.leg_ticks(&lead), self.leg_ticks(&tail));
        let (lead_cells, tail_cells) = (path_length(&lead) / res, path_length(&tail) / res);
        let last_reserved = self
            .reservations
            .iter()
            .map(|r| r.trajectory.end_time())
            .fold(self.free_after, f64::max);
        // After every reservation has ended the world stands still: waiting gains nothing, and
        // states differing only in time are the same state.
        let still = (last_reserved / dt).ceil() as usize + 1;
        let table = Table::new(self.reservations, dt, still, res * std::f64::consts::SQRT_2);
        let free_tick = (self.free_after / dt).ceil();
        let weight = self.config.length_weight;
        let hw = self.config.heuristic_weight;
        // Arrival time in steps (never before the goal is free for good) plus the weighted
        // cells still to drive: a lower bound of the remaining cost.
        let h = |place: Place, tick: usize| {
            let (steps, cells) = match place {
                Place::Start => (
                    lead_ticks as f64 + self.distance.steps[self.ends.start_cell] as f64,
                    lead_cells + self.distance.metres[self.ends.start_cell] / res,
                ),
                Place::Cell(c) => (self.distance.steps[c] as f64, self.distance.metres[c] / res),
                Place::Goal => return 0.0,
            };
            let steps = (steps + tail_ticks as f64).max(free_tick - tick as f64);
            steps + weight * (cells + tail_cells)
        };
        let mut states = vec![State {
            place: Place::Start,
            tick: 0,
            parent: usize::MAX,
        }];
        let mut open = BinaryHeap::new();
        open.push(Entry {
            f: hw * h(Place::Start, 0),
            g: 0.0,
            node: 0,
        });
        let mut closed: HashSet<u64, BuildHasherDefault<KeyHasher>> = HashSet::default();
        let n_cells = {
            let (nx, ny) = self.grid.size();
            (nx * ny) as u64
        };
        // One number per (place, time) state: place code × (still + 1) + time step.
        let key = |place: Place, tick: usize| {
            let code = match place {
                Place::Start => n_cells,
                Place::Cell(c) => c as u64,
                Place::Goal => n_cells + 1,
            };
            code * (still as u64 + 1) + tick.min(still) as u64
        };
        let mut expanded = 0usize;
        while let Some(Entry { g, node, .. }) = open.pop() {
            let State { place, tick, .. } = states[node];
            if place == Place::Goal {
                return (Ok(self.points(&states, node, &lead, &tail)), expanded);
            }
            if !closed.insert(key(place, tick)) {
                continue;
            }
            expanded += 1;
            if expanded >= self.limit {
                return (Err(Blocked::SearchLimit(expanded)), expanded);
            }
            let mut push = |place: Place, ticks: usize, cells: f64| {
                let tick = tick + ticks;
                if closed.contains(&key(place, tick)) {
                    return;
                }
                states.push(State {
                    place,
                    tick,
                    parent: node,
                });
                let g = g + ticks as f64 + weight * cells;
                open.push(Entry {
                    f: g + hw * h(place, tick),
                    g,
                    node: states.len() - 1,
                });
            };
            let t = tick as f64 * dt;
            let t1 = (tick + 1) as f64 * dt;
            match place {
                Place::Start => {
                    let here = lead[0];
                    if tick < still && table.clear(tick, here, t, here, t1) {
                        push(Place::Start, 1, 0.0);
                    }
                    let timed = timed_leg(&lead, t, (tick + lead_ticks) as f64 * dt);
                    if trajectory_conflict_free(self.reservations, &timed) {
                        push(Place::Cell(self.ends.start_cell), lead_ticks, lead_cells);
                    }
                }
                Place::Cell(c) => {
                    let here = self.centre(c);
                    if tick < still && table.clear(tick, here, t, here, t1) {
                        push(Place::Cell(c), 1, 0.0);
                    }
                    for (dx, dy, len) in MOVES {
                        let Some(j) = neighbour(self.grid, c, dx, dy) else {
                            continue;
                        };
                        if self.distance.steps[j] != u32::MAX
                            && table.clear(tick, here, t, self.centre(j), t1)
                        {
                            push(Place::Cell(j), 1, len);
                        }
                    }
                    let arrival = (tick + tail_ticks) as f64 * dt;
                    if c == self.ends.goal_cell
                        && arrival >= self.free_after
                        && trajectory_conflict_free(
                            self.reservations,
                            &timed_leg(&tail, t, arrival),
                        )
                    {
                        push(Place::Goal, tail_ticks, tail_cells);
                    }
                }
                Place::Goal => {}
            }
        }
        (Err(Blocked::NoPath { expanded }), expanded)
    }

    /// The timed points of the state chain ending at `last`.
    fn points(
        &self,
        states: &[State],
        last: usize,
        lead: &[Vec2],
        tail: &[Vec2],
    ) -> Vec<(Vec2, f64)> {
        let dt = self.dt();
        let mut chain = vec![last];
        while let Some(&s) = chain.last() {
            match states[s].parent {
                usize::MAX => break,
                p => chain.push(p),
            }
        }
        chain.reverse();
        let mut points: Vec<(Vec2, f64)> = vec![(lead[0], 0.0)];
        for w in chain.windows(2) {
            let (a, b) = (states[w[0]], states[w[1]]);
            let (ta, tb) = (a.tick as f64 * dt, b.tick as f64 * dt);
            match (a.place, b.place) {
                (Place::Start, Place::Start) => points.push((lead[0], tb)),
                (Place::Start, Place::Cell(_)) => {
                    points.extend(timed_leg(lead, ta, tb).into_iter().skip(1))
                }
                (Place::Cell(_), Place::Goal) => {
                    points.extend(timed_leg(tail, ta, tb).into_iter().skip(1))
                }
                (_, Place::Cell(c)) => points.push((self.centre(c), tb)),
                _ => {}
            }
        }
        points
    }
}
