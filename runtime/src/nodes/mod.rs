//! The nodes of a team, independent of where they run: one robot node and one organizer node per
//! robot and the control logic. In one process (`cotransport run`) they share an in-process bus
//! and the simulator; over LCM each robot's node and organizer are processes of their own. Each
//! node is stepped by tasks of the executor's plan ([`crate::plan`]), never by a loop of its own.

pub mod io;
pub mod logic;
pub mod organizer;
pub mod robot;
pub mod robot_task;
pub mod team_push;
pub mod team_setup;
