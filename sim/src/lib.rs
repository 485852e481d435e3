//! Planar physics simulator: stick-slip friction on a polygon, Mecanum robots, compliant force sensors, tracking, the sim HAL backend.
