//! Hardware abstraction layer: the traits the control code talks to (motors, load cell, tracking, clock) and the mock backend.
