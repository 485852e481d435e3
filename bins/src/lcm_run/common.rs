//! What the processes of a multi-process run share, from the runtime ([`runtime::lcm`]) and its
//! topic table ([`runtime::channels`]).

pub use runtime::channels::{
    RECORDER_ID, TRACKING, WORLD_ID, assignment_channel, organizer_id, robot_node_id as robot_id,
    sensors_channel, wheel_channel,
};
pub use runtime::lcm::{
    ClockOffset, LcmRobotTracking, LcmTracking, ProcessArgs, SharedBus, frame_from,
    install_stop_handler, stop_requested, warn_auth_failures,
};
