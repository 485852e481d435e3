//! The team's plan: every periodic task of a transport, with its rate, offset, overrun policy
//! and where it runs. The in-process simulation steps the whole plan on one executor; each LCM
//! process and the robot binary registers its own slice of the same plan
//! ([`TaskPlan::slice`]), so rates and phases are defined once (docs/runtime.md has the diagram).

use crate::executor::OverrunPolicy;
use std::time::Duration;

/// Period of the robot's control loop (the paper's 100 Hz).
pub const CONTROL_PERIOD: Duration = Duration::from_millis(10);
/// Period of the control logic (the paper's 10 Hz).
pub const LOGIC_PERIOD: Duration = Duration::from_millis(100);
/// The logic runs half a period after the control loop's releases, so a new wrench is never
/// released in the same instant as the ticks that read it.
pub const LOGIC_OFFSET: Duration = Duration::from_millis(50);
/// Period of the organizers' negotiation messages.
pub const NEGOTIATION_PERIOD: Duration = Duration::from_millis(10);
/// The negotiation runs between two control ticks.
pub const NEGOTIATION_OFFSET: Duration = Duration::from_millis(5);
/// The organizers' first planning, after the first tracking frames have arrived.
pub const PLANNING_START: Duration = Duration::from_millis(200);
/// Consecutive overruns of a hard-deadline task that end the plan (safety's own watchdog
/// latches a standstill long before: this is the backstop, docs/runtime.md).
pub const HARD_OVERRUN_LIMIT: u32 = 10;

/// What a task does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Robot i's 100 Hz tick: estimation, safety, mode machine, force allocation, hybrid PI.
    Control(usize),
    /// Robot i's organizer exchanging negotiation messages.
    Negotiation(usize),
    /// Robot i's organizer planning (formation synthesis, navigation): may take long.
    Planning(usize),
    /// Robot i's approach MPC (its own rate, the MPC's step; may allocate, off the 100 Hz
    /// release): drives Navigate through the controller's lock-free link.
    Approach(usize),
    /// Robot i's replica of the control logic: the desired wrench from the object's deviation
    /// from its path, handed straight to robot i's controller.
    Logic(usize),
}

impl Role {
    /// The task's name in logs and statistics.
    pub fn name(self) -> &'static str {
        match self {
            Role::Control(_) => "robot-control",
            Role::Negotiation(_) => "organizer-negotiation",
            Role::Planning(_) => "organizer-planning",
            Role::Approach(_) => "approach-mpc",
            Role::Logic(_) => "logic",
        }
    }

    /// The robot whose process runs the task.
    pub fn robot(self) -> usize {
        match self {
            Role::Control(i)
            | Role::Approach(i)
            | Role::Negotiation(i)
            | Role::Planning(i)
            | Role::Logic(i) => i,
        }
    }
}

/// One entry of the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskSpec {
    /// What the task does.
    pub role: Role,
    /// Its period.
    pub period: Duration,
    /// Its first release after the plan's start.
    pub offset: Duration,
    /// What overruns mean for it.
    pub policy: OverrunPolicy,
}

/// Which process runs a slice of the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Process {
    /// Robot i's controller and its control logic replica.
    Robot(usize),
    /// Robot i's organizer.
    Organizer(usize),
}

/// The team's periodic tasks, each with its period, offset, overrun policy and the process
/// that runs it (not the team's set-up, which is `organization::TeamPlan`).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskPlan {
    tasks: Vec<TaskSpec>,
}

impl TaskPlan {
    /// The plan of `robots` robots whose organizers plan every `planning_period` (staggered
    /// across the team, so that their searches do not all fall in one instant), with an approach
    /// MPC task per robot every `approach_period` (`None`: no MPC, the controller's own path
    /// follower drives Navigate).
    pub fn new(
        robots: usize,
        planning_period: Duration,
        approach_period: Option<Duration>,
    ) -> Self {
        let mut tasks = Vec::with_capacity(5 * robots);
        for i in 0..robots {
            tasks.push(TaskSpec {
                role: Role::Control(i),
                period: CONTROL_PERIOD,
                offset: Duration::ZERO,
                policy: OverrunPolicy::Limit(HARD_OVERRUN_LIMIT),
            });
        }
        if let Some(period) = approach_period {
            // Registered after the control ticks: at a common release the MPC plans from the
            // state the tick has just published.
            for i in 0..robots {
                tasks.push(TaskSpec {
                    role: Role::Approach(i),
                    period,
                    offset: Duration::ZERO,
                    policy: OverrunPolicy::Tolerate,
                });
            }
        }
        for i in 0..robots {
            tasks.push(TaskSpec {
                role: Role::Negotiation(i),
                period: NEGOTIATION_PERIOD,
                offset: NEGOTIATION_OFFSET,
                policy: OverrunPolicy::Tolerate,
            });
            tasks.push(TaskSpec {
                role: Role::Planning(i),
                period: planning_period,
                offset: planning_period.mul_f64(i as f64 / robots.max(1) as f64) + PLANNING_START,
                policy: OverrunPolicy::Tolerate,
            });
        }
        for i in 0..robots {
            tasks.push(TaskSpec {
                role: Role::Logic(i),
                period: LOGIC_PERIOD,
                offset: LOGIC_OFFSET,
                policy: OverrunPolicy::Tolerate,
            });
        }
        Self { tasks }
    }

    /// Every task, in registration order (control ticks first, so that at a common release the
    /// robots act on the previous instant's messages, as the in-process run always has).
    pub fn tasks(&self) -> &[TaskSpec] {
        &self.tasks
    }

    /// The tasks `process` runs.
    pub fn slice(&self, process: Process) -> impl Iterator<Item = &TaskSpec> + '_ {
        self.tasks.iter().filter(move |t| match (process, t.role) {
            (Process::Robot(index), Role::Control(i) | Role::Approach(i) | Role::Logic(i)) => {
                i == index
            }
            (Process::Organizer(index), Role::Negotiation(i) | Role::Planning(i)) => i == index,
            _ => false,
        })
    }

    /// The spec of `role`, if the plan has it.
    pub fn spec(&self, role: Role) -> Option<&TaskSpec> {
        self.tasks.iter().find(|t| t.role == role)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slices_partition_the_plan() {
        let plan = TaskPlan::new(
            4,
            Duration::from_millis(500),
            Some(Duration::from_millis(100)),
        );
        let mut covered = 0;
        for i in 0..4 {
            covered += plan.slice(Process::Robot(i)).count();
            covered += plan.slice(Process::Organizer(i)).count();
        }
        assert_eq!(covered, plan.tasks().len());
        assert_eq!(plan.tasks().len(), 20);
        let robot2: Vec<_> = plan.slice(Process::Robot(2)).map(|t| t.role).collect();
        assert_eq!(
            robot2,
            [Role::Control(2), Role::Approach(2), Role::Logic(2)]
        );
    }

    #[test]
    fn planning_is_staggered_and_background() {
        let plan = TaskPlan::new(4, Duration::from_millis(400), None);
        let offsets: Vec<_> = (0..4)
            .map(|i| plan.spec(Role::Planning(i)).unwrap().offset.as_millis())
            .collect();
        assert_eq!(offsets, [200, 300, 400, 500]);
        assert_eq!(
            plan.spec(Role::Planning(2)).unwrap().policy,
            OverrunPolicy::Tolerate
        );
        assert_eq!(
            plan.spec(Role::Control(3)).unwrap().policy,
            OverrunPolicy::Limit(HARD_OVERRUN_LIMIT)
        );
    }
}
