#![warn(missing_docs)]
//! State estimation for one robot: load-cell tare and filtering ([`force`]), contact detection
//! ([`contact`]), pose/velocity of the robot and the object from tracking ([`pose_filter`],
//! [`tracking`]), and the reference path with progress tracking ([`path`], [`progress`]).
//!
//! Everything used in the 100 Hz loop is allocation-free after construction; unusable inputs
//! (NaN, stale, faulty, out of order) are reported as typed rejections, never passed on as
//! numbers.

pub mod contact;
pub mod error;
pub mod force;
pub mod kalman;
pub mod path;
pub mod pose_filter;
pub mod progress;
pub mod ring;
pub mod tracking;

pub use contact::{ContactChange, ContactConfig, ContactDetector};
pub use error::ConfigError;
pub use force::{ForceEstimate, ForceEstimator, ForceFilterConfig, ForceRejection, ForceUpdate};
pub use path::{DEFAULT_CHARACTERISTIC_RADIUS_M, Path, PathError, PathPoint, PathSpec};
pub use pose_filter::{PoseEstimate, PoseFilter, PoseFilterConfig, PoseRejection, Twist2};
pub use progress::{PathReference, PathTracker, PathTrackerConfig};
pub use tracking::{PoseIngest, TrackingEstimator, TrackingIngest};
