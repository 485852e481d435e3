//! Onboard control: force allocation QP, hybrid position/force controller, Mecanum kinematics, approach MPC, robot modes, desired wrench from the path, the scheduled executor.
