//! Safety logic: watchdog, latched standstill, limits, admissible state space.
