//! The ROS domain of every test that opens DDS, in one list: tests run side
//! by side in one process, and two that shared a domain would read each
//! other's nodes. (Outside this binary: `.ci/run` uses 91, `tests/ament` 93,
//! `tests/ros2` 7 in a network namespace, `benches/node_tick.rs` 199.)

macro_rules! domains {
    ($($name:ident = $id:expr,)*) => {
        $(pub const $name: u16 = $id;)*
        const ALL: &[(&str, u16)] = &[$((stringify!($name), $id)),*];
    };
}

domains! {
    SENSORS_AND_COMMANDS = 161,
    POLICY_SWAP = 162,
    RESTART = 163,
    NAN_POLICY = 164,
    RECORDING_REPLAYS = 165,
    SENSOR_FLOOD = 166,
    CLI_NODE = 167,
    REMAPPED_NAMES = 168,
    LATE_JOINER = 169,
    DDS_FAULTS = 170,
    BAD_POLICY_AT_START = 171,
    SIMULATED_TIME = 172,
    CLOCK_JUMPS_BACK = 173,
    LIFECYCLE = 174,
    OTHER_DISTRIBUTION = 175,
    CYCLONE_SERVICES = 176,
    CRASH = 177,
    SOAK = 178,
    STALLED_DISK = 179,
    BEHAVIOUR_LAYER = 180,
    LAYER_STOPS = 181,
    REMOTE_CLOSED = 182,
}

#[test]
fn every_dds_test_has_a_domain_of_its_own() {
    for (i, (a, id)) in ALL.iter().enumerate() {
        if let Some((b, _)) = ALL[i + 1..].iter().find(|(_, other)| other == id) {
            panic!("{a} and {b} share ROS domain {id}");
        }
        // DDS maps domains above 232 to no valid UDP port.
        assert!(*id <= 232, "{a}: domain {id} has no port");
    }
}
