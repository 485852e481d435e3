//! State estimation: load-cell tare and filtering, contact detection, pose/velocity estimation from tracking, path progress.
