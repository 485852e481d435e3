//! The `.lcm` definitions as data, and LCM's fingerprint computed from them exactly as lcm-gen
//! does: a base hash over member names, primitive type names and array dimensions
//! (`lcm_struct_hash` in lcmgen.c), then per type `rotl1(base + Σ nested members' hashes)`
//! (the generated `_get_hash_recursive`). Struct names are deliberately not hashed (LCM's rule),
//! so a renamed type still decodes; a renamed *member* does not.

/// A member's type.
#[derive(Debug, Clone, Copy)]
pub enum Ty {
    /// A primitive, by its LCM name (`int64_t`, `double`, `boolean`, `byte`, `string`, …).
    Primitive(&'static str),
    /// A nested struct.
    Struct(&'static Schema),
}

/// One array dimension.
#[derive(Debug, Clone, Copy)]
pub enum Dim {
    /// `[3]`.
    Const(&'static str),
    /// `[num_x]`: sized by another member.
    Var(&'static str),
}

/// One member of a struct.
#[derive(Debug, Clone, Copy)]
pub struct Member {
    /// Member name as in the `.lcm` file.
    pub name: &'static str,
    /// Its type.
    pub ty: Ty,
    /// Array dimensions, outermost first (empty for a scalar).
    pub dims: &'static [Dim],
}

/// One `.lcm` struct.
#[derive(Debug, Clone, Copy)]
pub struct Schema {
    /// Full name, `package.struct`.
    pub name: &'static str,
    /// Members in file order.
    pub members: &'static [Member],
}

const fn hash_update(v: i64, c: i64) -> i64 {
    // lcmgen.c: v = ((v<<8) ^ (v>>55)) + c, on int64_t (arithmetic right shift) with the
    // character as a signed char; our names are ASCII, so that sign never matters.
    ((v << 8) ^ (v >> 55)).wrapping_add(c)
}

const fn hash_string(mut v: i64, s: &str) -> i64 {
    let b = s.as_bytes();
    v = hash_update(v, (b.len() as u8) as i8 as i64);
    let mut i = 0;
    while i < b.len() {
        v = hash_update(v, b[i] as i8 as i64);
        i += 1;
    }
    v
}

impl Schema {
    /// lcm-gen's base hash (the constant in generated code).
    pub const fn base_hash(&self) -> u64 {
        let mut v: i64 = 0x1234_5678;
        let mut i = 0;
        while i < self.members.len() {
            let m = &self.members[i];
            v = hash_string(v, m.name);
            if let Ty::Primitive(p) = m.ty {
                v = hash_string(v, p);
            }
            v = hash_update(v, m.dims.len() as i64);
            let mut j = 0;
            while j < m.dims.len() {
                let (mode, size) = match m.dims[j] {
                    Dim::Const(s) => (0, s),
                    Dim::Var(s) => (1, s),
                };
                v = hash_update(v, mode);
                v = hash_string(v, size);
                j += 1;
            }
            i += 1;
        }
        v as u64
    }

    /// The fingerprint that leads every encoded message of this type.
    pub const fn fingerprint(&self) -> u64 {
        // Our types are not recursive, so lcm-gen's guard against cycles never triggers.
        let mut h = self.base_hash();
        let mut i = 0;
        while i < self.members.len() {
            if let Ty::Struct(s) = self.members[i].ty {
                h = h.wrapping_add(s.fingerprint());
            }
            i += 1;
        }
        h.rotate_left(1)
    }
}

const fn prim(name: &'static str, ty: &'static str) -> Member {
    Member {
        name,
        ty: Ty::Primitive(ty),
        dims: &[],
    }
}

const fn prim_arr(name: &'static str, ty: &'static str, dims: &'static [Dim]) -> Member {
    Member {
        name,
        ty: Ty::Primitive(ty),
        dims,
    }
}

const HDR: Member = Member {
    name: "hdr",
    ty: Ty::Struct(&HEADER),
    dims: &[],
};

/// `cotransport.header`.
pub static HEADER: Schema = Schema {
    name: "cotransport.header",
    members: &[
        prim("sender", "int64_t"),
        prim("session", "int64_t"),
        prim("seq", "int64_t"),
        prim("sent_at", "double"),
    ],
};

/// `cotransport.robot_status`.
pub static ROBOT_STATUS: Schema = Schema {
    name: "cotransport.robot_status",
    members: &[
        HDR,
        prim("robot", "int64_t"),
        prim("stamp", "double"),
        prim("mode", "byte"),
        prim("formation", "int64_t"),
        prim("in_contact", "boolean"),
        prim("near_target", "boolean"),
        prim("f_des", "double"),
        prim("f_meas", "double"),
        prim_arr("pose", "double", &[Dim::Const("3")]),
        prim("lateral_error", "double"),
        prim("orientation_error", "double"),
        prim("allocation_infeasible", "boolean"),
        prim("standstill", "string"),
    ],
};

/// `cotransport.tracked_robot`.
pub static TRACKED_ROBOT: Schema = Schema {
    name: "cotransport.tracked_robot",
    members: &[
        prim("robot", "int64_t"),
        prim_arr("pose", "double", &[Dim::Const("3")]),
    ],
};

/// `cotransport.tracking_poses`.
pub static TRACKING_POSES: Schema = Schema {
    name: "cotransport.tracking_poses",
    members: &[
        HDR,
        prim("stamp", "double"),
        prim("object_visible", "boolean"),
        prim_arr("object_pose", "double", &[Dim::Const("3")]),
        prim("num_robots", "int32_t"),
        Member {
            name: "robots",
            ty: Ty::Struct(&TRACKED_ROBOT),
            dims: &[Dim::Var("num_robots")],
        },
    ],
};

/// `cotransport.desired_wrench`.
pub static DESIRED_WRENCH: Schema = Schema {
    name: "cotransport.desired_wrench",
    members: &[
        HDR,
        prim("stamp", "double"),
        prim_arr("f_d", "double", &[Dim::Const("3")]),
        prim("num_lookahead", "int32_t"),
        prim_arr(
            "lookahead",
            "double",
            &[Dim::Var("num_lookahead"), Dim::Const("3")],
        ),
        prim("progress", "double"),
        prim("finished", "boolean"),
    ],
};

/// `cotransport.formation_proposal`.
pub static FORMATION_PROPOSAL: Schema = Schema {
    name: "cotransport.formation_proposal",
    members: &[
        HDR,
        prim("round", "int64_t"),
        prim("num_positions", "int32_t"),
        prim_arr("positions", "double", &[Dim::Var("num_positions")]),
        prim("num_targets", "int32_t"),
        prim_arr(
            "targets",
            "double",
            &[Dim::Var("num_targets"), Dim::Const("2")],
        ),
        prim("cost", "double"),
        prim("feasible", "boolean"),
        prim("margin", "double"),
        prim_arr("robot_position", "double", &[Dim::Const("2")]),
        prim("num_have", "int32_t"),
        prim_arr("have", "int64_t", &[Dim::Var("num_have")]),
    ],
};

/// `cotransport.agreement`.
pub static AGREEMENT: Schema = Schema {
    name: "cotransport.agreement",
    members: &[
        HDR,
        prim("round", "int64_t"),
        prim("chosen", "int64_t"),
        prim("digest", "int64_t"),
        prim("num_assignment", "int32_t"),
        prim_arr("assignment", "int32_t", &[Dim::Var("num_assignment")]),
        prim("num_have", "int32_t"),
        prim_arr("have", "int64_t", &[Dim::Var("num_have")]),
        prim("decided_at", "double"),
    ],
};

/// `cotransport.position_claim`.
pub static POSITION_CLAIM: Schema = Schema {
    name: "cotransport.position_claim",
    members: &[
        HDR,
        prim("round", "int64_t"),
        prim("slot", "int32_t"),
        prim("position", "double"),
    ],
};

/// `cotransport.wheel_command`.
pub static WHEEL_COMMAND: Schema = Schema {
    name: "cotransport.wheel_command",
    members: &[
        HDR,
        prim("robot", "int64_t"),
        prim("stamp", "double"),
        prim_arr("rad_s", "double", &[Dim::Const("4")]),
    ],
};

/// `cotransport.robot_sensors`.
pub static ROBOT_SENSORS: Schema = Schema {
    name: "cotransport.robot_sensors",
    members: &[
        HDR,
        prim("robot", "int64_t"),
        prim("wheel_stamp", "double"),
        prim_arr("wheel_rad_s", "double", &[Dim::Const("4")]),
        prim("force_stamp", "double"),
        prim("force_n", "double"),
        prim("force_status", "byte"),
    ],
};

/// `cotransport.standstill`.
pub static STANDSTILL: Schema = Schema {
    name: "cotransport.standstill",
    members: &[
        HDR,
        prim("source", "int64_t"),
        prim("kind", "byte"),
        prim("detail", "byte"),
        prim_arr("counts", "int64_t", &[Dim::Const("2")]),
        prim_arr("values", "double", &[Dim::Const("3")]),
    ],
};

/// `cotransport.assignment`.
pub static ASSIGNMENT: Schema = Schema {
    name: "cotransport.assignment",
    members: &[
        HDR,
        prim("robot", "int64_t"),
        prim("formation", "int64_t"),
        prim("slot", "int32_t"),
        prim("num_positions", "int32_t"),
        prim_arr("positions", "double", &[Dim::Var("num_positions")]),
        prim_arr("f_max", "double", &[Dim::Var("num_positions")]),
        prim("num_waypoints", "int32_t"),
        prim_arr(
            "waypoints",
            "double",
            &[Dim::Var("num_waypoints"), Dim::Const("2")],
        ),
        prim("time_zero", "double"),
        prim("num_times", "int32_t"),
        prim_arr("times", "double", &[Dim::Var("num_times")]),
    ],
};

/// Every type, for lookup by fingerprint and for the lcm-gen cross-check.
pub static ALL: [&Schema; 12] = [
    &HEADER,
    &ROBOT_STATUS,
    &TRACKED_ROBOT,
    &TRACKING_POSES,
    &DESIRED_WRENCH,
    &FORMATION_PROPOSAL,
    &AGREEMENT,
    &POSITION_CLAIM,
    &WHEEL_COMMAND,
    &ROBOT_SENSORS,
    &STANDSTILL,
    &ASSIGNMENT,
];

#[cfg(test)]
mod tests {
    use super::*;

    /// The constants lcm-gen 1.3.1 printed into the generated Python (`_get_hash_recursive`) for
    /// `comms/lcm/*.lcm`; `tests/lcmgen_fingerprint.rs` re-runs lcm-gen and compares live.
    #[test]
    fn base_hashes_match_lcm_gen_output() {
        let expected: [(&Schema, u64); 12] = [
            (&HEADER, 0x13a1ae83a9b8bb70),
            (&ROBOT_STATUS, 0xefa9377aac599da6),
            (&TRACKED_ROBOT, 0x1a28af634fd820b2),
            (&TRACKING_POSES, 0x16ae746188a48717),
            (&DESIRED_WRENCH, 0xec89a217ca2cad76),
            (&FORMATION_PROPOSAL, 0x70363da0820e4e6d),
            (&AGREEMENT, 0x3e13bcf1976fb8de),
            (&POSITION_CLAIM, 0xa04ec06026e05b8f),
            (&WHEEL_COMMAND, 0xe12688f6e6a84baa),
            (&ROBOT_SENSORS, 0x181e3e86b2fcc471),
            (&STANDSTILL, 0x2be50b20980b2707),
            (&ASSIGNMENT, 0xa960b549c145acff),
        ];
        for (s, h) in expected {
            assert_eq!(s.base_hash(), h, "{}", s.name);
        }
    }

    #[test]
    fn fingerprints_are_distinct() {
        let mut f: Vec<u64> = ALL.iter().map(|s| s.fingerprint()).collect();
        f.sort_unstable();
        f.dedup();
        assert_eq!(f.len(), ALL.len());
    }
}
