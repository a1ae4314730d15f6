use super::*;
use crate::config::Block;

fn blk(from: Group, to: Group) -> Block {
    Block { from, to }
}

fn cfg(internal: usize, blocks: Vec<Block>) -> NetworkConfig {
    NetworkConfig { internal, blocks, ..NetworkConfig::default() }
}

fn index_of(net: &Network, name: &str) -> usize {
    net.param_names().iter().position(|n| n == name).unwrap_or_else(|| panic!("{name}"))
}

/// A parameter vector of zeros with every time constant 1 (no memory), then `set`.
fn params_with(net: &Network, set: &[(&str, f64)]) -> Vec<f64> {
    let mut p: Vec<f64> = net
        .param_kinds()
        .iter()
        .map(|k| if *k == ParamKind::TimeConstant { 1.0 } else { 0.0 })
        .collect();
    for (name, v) in set {
        p[index_of(net, name)] = *v;
    }
    p
}

fn run(net: &mut Network, s: &[f64; N_SENSORS]) -> [f64; N_MOTORS] {
    let mut m = [0.0; N_MOTORS];
    net.step(s, &mut m);
    m
}

#[test]
fn default_topology_has_381_parameters() {
    let net = Network::new(&NetworkConfig::default()).unwrap();
    assert_eq!(net.n_params(), 381);
    assert_eq!((net.n_weights(), net.n_biases(), net.n_time_constants()), (366, 7, 8));
    let kinds = net.param_kinds();
    assert_eq!(kinds.iter().filter(|k| **k == ParamKind::Weight).count(), 366);
    assert_eq!(kinds.iter().filter(|k| **k == ParamKind::Bias).count(), 7);
    assert_eq!(kinds.iter().filter(|k| **k == ParamKind::TimeConstant).count(), 8);
    assert_eq!(net.group_size(Group::Internal), 5);
}

#[test]
fn recurrence_off_drops_the_internal_block() {
    let c = NetworkConfig { recurrent: false, ..NetworkConfig::default() };
    let net = Network::new(&c).unwrap();
    assert_eq!(net.n_params(), 381 - 25);
    assert!(net.param_names().iter().all(|n| !n.contains("internal[0]->internal")));
    // The memory test of recurrent_state_carries_across_steps: now no memory.
    use Group::*;
    let c = NetworkConfig {
        recurrent: false,
        ..cfg(1, vec![blk(Internal, Internal), blk(Internal, ArmMotors)])
    };
    let mut net = Network::new(&c).unwrap();
    net.set_params(&params_with(&net, &[("w:internal[0]->arm_motors[0]", 1.0)])).unwrap();
    for _ in 0..3 {
        run(&mut net, &[0.0; N_SENSORS]);
        assert_eq!(net.output(Internal), [0.5]);
    }
}

#[test]
fn another_topology_counts_its_blocks() {
    use Group::*;
    let c = cfg(
        3,
        vec![
            blk(Vision, Internal),
            blk(Internal, Internal),
            blk(Internal, ArmMotors),
            blk(Touch, HandMotors),
        ],
    );
    let net = Network::new(&c).unwrap();
    // 3*3 + 3*3 + 3*14 + 6*2 = 72 weights; 3 + 2 biases; 8 time constants.
    assert_eq!(net.n_weights(), 72);
    assert_eq!(net.n_params(), 72 + 5 + 8);
    // No blocks at all: only the biases and time constants remain.
    assert_eq!(Network::new(&cfg(0, vec![])).unwrap().n_params(), 2 + 8);
}

#[test]
fn parameter_names_follow_the_documented_order() {
    let net = Network::new(&NetworkConfig::default()).unwrap();
    let names = net.param_names();
    assert_eq!(names.len(), 381);
    // First block vision -> arm_motors, row-major target x source.
    assert_eq!(names[0], "w:vision[0]->arm_motors[0]");
    assert_eq!(names[1], "w:vision[1]->arm_motors[0]");
    assert_eq!(names[3], "w:vision[0]->arm_motors[1]");
    assert_eq!(names[41], "w:vision[2]->arm_motors[13]");
    assert_eq!(names[42], "w:arm_proprio[0]->arm_motors[0]");
    assert_eq!(names[365], "w:internal[4]->hand_motors[1]");
    assert_eq!(names[366], "b:internal[0]");
    assert_eq!(names[370], "b:internal[4]");
    assert_eq!(names[371], "b:hand_motors[0]");
    assert_eq!(names[372], "b:hand_motors[1]");
    assert_eq!(names[373], "tau:touch[0]");
    assert_eq!(names[378], "tau:touch[5]");
    assert_eq!(names[379], "tau:hand_motors[0]");
    assert_eq!(names[380], "tau:hand_motors[1]");
    assert_eq!(net.param_name(381), None);
    let unique: std::collections::HashSet<_> = names.iter().collect();
    assert_eq!(unique.len(), 381);
}

#[test]
fn logistic_slopes_at_hand_computed_points() {
    use Group::*;
    let c = cfg(1, vec![blk(Vision, Internal), blk(Vision, ArmMotors)]);
    let mut net = Network::new(&c).unwrap();
    let p = params_with(
        &net,
        &[
            ("w:vision[0]->internal[0]", 2.0),
            ("w:vision[0]->arm_motors[3]", 2.0),
            ("b:hand_motors[1]", 2.0),
        ],
    );
    net.set_params(&p).unwrap();
    let mut s = [0.0; N_SENSORS];
    s[0] = 1.0;
    let m = run(&mut net, &s);
    // Internal: slope 0.5 on net 2 -> 1 / (1 + e^-1).
    assert!((net.output(Internal)[0] - 0.7310585786300049).abs() < 1e-15);
    // Arm motor: slope 1 on net 2 -> 1 / (1 + e^-2); the others have no input, no bias.
    assert!((m[3] - 0.8807970779778823).abs() < 1e-15);
    for (j, &v) in m[..14].iter().enumerate() {
        if j != 3 {
            assert_eq!(v, 0.5, "arm motor {j}");
        }
    }
    // Hand motors with tau 1: bias 2 -> 1 / (1 + e^-2); bias 0 -> 0.5.
    assert_eq!(m[14], 0.5);
    assert!((m[15] - 0.8807970779778823).abs() < 1e-15);
}

#[test]
fn leaky_unit_with_time_constant_one_has_no_memory() {
    let mut net = Network::new(&NetworkConfig::default()).unwrap();
    net.set_params(&params_with(&net, &[])).unwrap();
    let mut s = [0.0; N_SENSORS];
    s[TOUCH_AT + 2] = 0.6;
    run(&mut net, &s);
    assert_eq!(net.output(Group::Touch)[2], 0.6);
    s[TOUCH_AT + 2] = 0.0;
    run(&mut net, &s);
    assert_eq!(net.output(Group::Touch)[2], 0.0);
    // Hand motors with tau 1 and bias 0 follow their activity 0.5 from the first step.
    assert_eq!(run(&mut net, &s)[14..], [0.5, 0.5]);
}

#[test]
fn slow_leaky_units_integrate() {
    let mut net = Network::new(&NetworkConfig::default()).unwrap();
    let p = params_with(
        &net,
        &[
            ("tau:touch[0]", 0.5),
            ("tau:touch[1]", 0.0),
            ("tau:hand_motors[0]", 0.25),
            ("tau:hand_motors[1]", 0.0),
        ],
    );
    net.set_params(&p).unwrap();
    let mut s = [0.0; N_SENSORS];
    s[TOUCH_AT] = 1.0;
    s[TOUCH_AT + 1] = 1.0;
    // Touch d = 0.5, input 1, 1, 0: 0.5, 0.75, 0.375. d = 0: frozen at 0.
    // Hand d = 0.25 on activity 0.5 from 0: 0.125, 0.21875, 0.2890625.
    let expect_touch = [0.5, 0.75, 0.375];
    let expect_hand = [0.125, 0.21875, 0.2890625];
    for k in 0..3 {
        if k == 2 {
            s[TOUCH_AT] = 0.0;
        }
        let m = run(&mut net, &s);
        assert_eq!(net.output(Group::Touch)[0], expect_touch[k], "step {k}");
        assert_eq!(net.output(Group::Touch)[1], 0.0, "step {k}");
        assert_eq!(m[14], expect_hand[k], "step {k}");
        assert_eq!(m[15], 0.0, "step {k}");
    }
    net.reset();
    assert_eq!(net.output(Group::Touch), [0.0; 6]);
    assert_eq!(run(&mut net, &s)[14], 0.125);
}

#[test]
fn recurrent_state_carries_across_steps_and_reset_clears_it() {
    use Group::*;
    let c = cfg(1, vec![blk(Internal, Internal), blk(Internal, ArmMotors)]);
    let mut net = Network::new(&c).unwrap();
    let p = params_with(
        &net,
        &[("w:internal[0]->internal[0]", 2.0), ("w:internal[0]->arm_motors[0]", 1.0)],
    );
    net.set_params(&p).unwrap();
    let s = [0.0; N_SENSORS];
    // y1 = logistic(0.5 * 0) = 0.5; y2 = logistic(0.5 * 2 * 0.5); y3 = logistic(y2).
    let y = [0.5, 0.6224593312018546, 0.6507776782147005];
    // Arm motor 0 reads this step's internal output: logistic(y_t).
    let a = [0.6224593312018546, 0.6507776782147005];
    for (k, &yk) in y.iter().enumerate() {
        let m = run(&mut net, &s);
        assert!((net.output(Internal)[0] - yk).abs() < 1e-15, "step {k}");
        if k < 2 {
            assert!((m[0] - a[k]).abs() < 1e-15, "step {k}");
        }
    }
    net.reset();
    assert_eq!(net.output(Internal), [0.0]);
    run(&mut net, &s);
    assert_eq!(net.output(Internal), [0.5]);
}

#[test]
fn decode_at_the_ends_and_the_middle() {
    for kind in [ParamKind::Weight, ParamKind::Bias] {
        assert_eq!(decode_gene(0, kind, 10.0), -10.0);
        assert_eq!(decode_gene(GENE_MAX, kind, 10.0), 10.0);
        // 10 * (65536 - 65535) / 65535
        assert_eq!(decode_gene(32768, kind, 10.0), 10.0 / 65535.0);
        assert_eq!(decode_gene(32767, kind, 10.0), -10.0 / 65535.0);
    }
    assert_eq!(decode_gene(0, ParamKind::TimeConstant, 10.0), 0.0);
    assert_eq!(decode_gene(GENE_MAX, ParamKind::TimeConstant, 10.0), 1.0);
    assert_eq!(decode_gene(32768, ParamKind::TimeConstant, 10.0), 32768.0 / 65535.0);

    let net = Network::new(&NetworkConfig::default()).unwrap();
    let p = net.decode(&vec![GENE_MAX; 381]).unwrap();
    assert!(p[..373].iter().all(|&v| v == 10.0));
    assert!(p[373..].iter().all(|&v| v == 1.0));
}

#[test]
fn every_gene_survives_decode_then_encode() {
    for kind in [ParamKind::Weight, ParamKind::TimeConstant] {
        for g in 0..=GENE_MAX {
            assert_eq!(encode_gene(decode_gene(g, kind, 10.0), kind, 10.0), g);
        }
    }
}

#[test]
fn set_genes_matches_decode_then_set_params() {
    let mut a = Network::new(&NetworkConfig::default()).unwrap();
    let mut b = a.clone();
    let genes: Vec<u16> = (0..381u32).map(|i| (i * 7919 % 65536) as u16).collect();
    a.set_genes(&genes).unwrap();
    b.set_params(&b.decode(&genes).unwrap()).unwrap();
    assert_eq!(a.params(), b.params());
    let s = [0.3; N_SENSORS];
    for _ in 0..5 {
        assert_eq!(run(&mut a, &s), run(&mut b, &s));
    }
}

#[test]
fn encode_clamps_to_the_range() {
    let net = Network::new(&NetworkConfig::default()).unwrap();
    let mut p = vec![0.0; 381];
    p[0] = 25.0;
    p[1] = -1e300;
    p[373] = 1.5;
    p[374] = -0.1;
    let g = net.encode(&p).unwrap();
    assert_eq!((g[0], g[1], g[373], g[374]), (GENE_MAX, 0, GENE_MAX, 0));
}

#[test]
fn bad_parameters_and_genes_are_errors() {
    let mut net = Network::new(&NetworkConfig::default()).unwrap();
    let e = net.set_params(&[0.0; 380]).unwrap_err();
    assert!(matches!(&e, CoreError::Genome(m) if m.contains("expected 381") && m.contains("380")));
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut p = vec![0.0; 381];
        p[5] = bad;
        let e = net.set_params(&p).unwrap_err();
        let CoreError::Genome(m) = &e else { panic!("{e:?}") };
        assert!(m.contains("parameter 5") && m.contains("w:vision[2]->arm_motors[1]"), "{m}");
        assert!(net.encode(&p).is_err());
    }
    let mut p = vec![0.0; 381];
    p[380] = 1.5;
    let e = net.set_params(&p).unwrap_err().to_string();
    assert!(e.contains("tau:hand_motors[1]") && e.contains("[0, 1]"), "{e}");
    assert!(matches!(net.set_genes(&[0; 382]), Err(CoreError::Genome(_))));
    assert!(matches!(net.decode(&[]), Err(CoreError::Genome(_))));
    assert!(matches!(net.encode(&[0.0; 3]), Err(CoreError::Genome(_))));
    // A failed call leaves the parameters untouched.
    assert!(net.params().iter().all(|&v| v == 0.0));
}

#[test]
fn bad_topologies_are_config_errors() {
    use Group::*;
    let cases: Vec<(NetworkConfig, &str)> = vec![
        (cfg(5, vec![blk(Internal, Vision)]), "network.blocks[0].to"),
        (cfg(5, vec![blk(Vision, ArmMotors), blk(ArmMotors, Internal)]), "network.blocks[1].from"),
        (cfg(5, vec![blk(HandMotors, ArmMotors)]), "network.blocks[0].from"),
        (cfg(5, vec![blk(Touch, HandMotors), blk(Touch, HandMotors)]), "network.blocks[1]"),
        (NetworkConfig { internal_slope: 0.0, ..NetworkConfig::default() }, "internal_slope"),
        (NetworkConfig { motor_slope: f64::NAN, ..NetworkConfig::default() }, "motor_slope"),
        (NetworkConfig { weight_range: -1.0, ..NetworkConfig::default() }, "weight_range"),
        (cfg(1 << 20, vec![blk(Internal, Internal)]), "network.blocks[0]"),
        (cfg(usize::MAX, vec![]), "network.internal"),
    ];
    for (c, key) in cases {
        match Network::new(&c) {
            Err(CoreError::Config(m)) => assert!(m.contains(key), "{key}: {m}"),
            other => panic!("{key}: {other:?}"),
        }
    }
}

proptest::proptest! {
    #[test]
    fn motors_stay_in_unit_interval(
        genes in proptest::collection::vec(proptest::num::u16::ANY, 381),
        s in proptest::collection::vec(-1.0f64..1.0, N_SENSORS * 3),
    ) {
        let mut net = Network::new(&NetworkConfig::default()).unwrap();
        net.set_genes(&genes).unwrap();
        for chunk in s.chunks_exact(N_SENSORS) {
            let m = run(&mut net, chunk.try_into().unwrap());
            proptest::prop_assert!(m.iter().all(|v| (0.0..=1.0).contains(v)), "{m:?}");
        }
    }

    #[test]
    fn params_round_trip_within_one_quantum(
        raw in proptest::collection::vec(0.0f64..1.0, 381),
    ) {
        let net = Network::new(&NetworkConfig::default()).unwrap();
        let p: Vec<f64> = raw
            .iter()
            .zip(net.param_kinds())
            .map(|(&u, k)| if *k == ParamKind::TimeConstant { u } else { 20.0 * u - 10.0 })
            .collect();
        let back = net.decode(&net.encode(&p).unwrap()).unwrap();
        for ((a, b), k) in p.iter().zip(&back).zip(net.param_kinds()) {
            let quantum = if *k == ParamKind::TimeConstant { 1.0 } else { 20.0 } / 65535.0;
            proptest::prop_assert!((a - b).abs() <= 0.5 * quantum + 1e-12, "{a} {b}");
        }
    }
}
