//! Tests of parsing, validation and the schema.

use super::*;

#[test]
fn defaults_round_trip_through_toml() {
    let c = Config::default();
    c.validate().unwrap();
    let back = Config::from_toml(&c.to_toml()).unwrap();
    assert_eq!(c, back);
}

#[test]
fn trials_name_the_training_objects_unless_a_test_object_replaces_them() {
    let mut s = SceneConfig { sphere_radius_m: 0.025, ..SceneConfig::default() };
    let sphere = ObjectSpec::new("sphere", ShapeKind::Sphere, &[0.025]);
    let cylinder = ObjectSpec::new("cylinder", ShapeKind::Cylinder, &[0.02, 0.06]);
    assert_eq!(s.training_object(ObjectKind::Sphere), sphere);
    assert_eq!(s.trial_object(ObjectKind::Cylinder), cylinder);
    let cube = ObjectSpec::new("cube", ShapeKind::Box, &[0.04; 3]);
    s.test_object = Some(cube.clone());
    assert_eq!(s.trial_object(ObjectKind::Sphere), cube);
    assert_eq!(s.trial_object(ObjectKind::Cylinder), cube);
    assert_eq!(s.training_object(ObjectKind::Cylinder), cylinder);
}

#[test]
fn unknown_key_is_named() {
    let e = Config::from_toml("[physics]\nsubstep = 3\n").unwrap_err();
    let m = e.to_string();
    assert!(m.contains("physics") && m.contains("substep"), "{m}");
    assert!(!m.contains('\n'));
}

#[test]
fn a_value_of_the_wrong_type_is_named_in_the_schemas_words_with_its_allowed_values() {
    let m = Config::from_toml("[evolution]\nmutation_rate = \"1e400\"\n").unwrap_err().to_string();
    assert_eq!(
        m,
        "evolution.mutation_rate: invalid type: string \"1e400\", expected a number; \
         allowed: [0, 1]"
    );
    let m = Config::from_toml("[trials]\ncount = -1\n").unwrap_err().to_string();
    assert_eq!(
        m,
        "trials.count: invalid value: integer `-1`, expected an integer >= 0; \
         allowed: integer >= 1; <= the number of postures"
    );
    let m = Config::from_toml("evolution = 1\n").unwrap_err().to_string();
    assert_eq!(m, "evolution: invalid type: integer `1`, expected a table");
    let m = Config::from_toml("[[evolution]]\n").unwrap_err().to_string();
    assert_eq!(m, "evolution: invalid type: array, expected a table ([evolution])");
}

#[test]
fn a_block_into_a_sensor_group_names_the_group_as_a_config_writes_it() {
    let text = "[network]\nblocks = [{ from = \"vision\", to = \"vision\" }]\n";
    let m = Config::from_toml(text).unwrap_err().to_string();
    assert!(m.starts_with("network.blocks[0].to = vision: must be one of"), "{m}");
    // A config is refused for a block out of a motor group as the network is: one rule.
    let text = "[network]\nblocks = [{ from = \"arm_motors\", to = \"internal\" }]\n";
    let m = Config::from_toml(text).unwrap_err().to_string();
    assert!(m.starts_with("network.blocks[0].from = arm_motors: must be a sensor group"), "{m}");
}

#[test]
fn allowed_values_are_given_for_a_key_not_for_a_field_inside_its_tables() {
    let text = "[[analysis.test_objects]]\nsize = 1\n";
    let m = Config::from_toml(text).unwrap_err().to_string();
    assert!(m.starts_with("analysis.test_objects[0].size: unknown field `size`"), "{m}");
    assert!(!m.contains("allowed:"), "{m}");
    let m = Config::from_toml("[scene]\nobject_xy_m = [0.0, \"a\"]\n").unwrap_err().to_string();
    assert!(
        m.starts_with(
            "scene.object_xy_m[1]: invalid type: string \"a\", expected a number; allowed:"
        ),
        "{m}"
    );
}

#[test]
fn issue_13_parents_times_copies_does_not_wrap_around() {
    let text = "[evolution]\nparents = 4611686018427387905\ncopies_per_parent = 4\n\
                population = 4";
    let m = Config::from_toml(text).unwrap_err().to_string();
    assert!(m.contains("evolution.population"), "{m}");
    let text = "[evolution]\nparents = 4\ncopies_per_parent = 4611686018427387905\n\
                population = 4";
    assert!(Config::from_toml(text).is_err());
}

#[test]
fn seeds_past_the_toml_integer_range_are_refused_naming_the_key() {
    let text = "[evolution]\nseed = 9223372036854775808";
    let m = Config::from_toml(text).unwrap_err().to_string();
    assert!(m.contains("evolution.seed = 9223372036854775808"), "{m}");
    let text = "[evolution]\nseed = 9223372036854775807";
    Config::from_toml(text).unwrap();
}

#[test]
fn one_copy_per_parent_is_refused_naming_the_key() {
    let text = "[evolution]\npopulation = 2\nparents = 2\ncopies_per_parent = 1";
    let m = Config::from_toml(text).unwrap_err().to_string();
    assert!(m.contains("evolution.copies_per_parent = 1") && m.contains(">= 2"), "{m}");
    let text = "[evolution]\npopulation = 4\nparents = 2\ncopies_per_parent = 2";
    Config::from_toml(text).unwrap();
}

#[test]
fn bad_values_are_named() {
    for (text, key) in [
        ("[physics]\npgs_iterations = 0", "physics.pgs_iterations"),
        ("[body]\ntotal_mass_kg = -1.0", "body.total_mass_kg"),
        ("[body]\nmp_flexion_deg = [10.0, -10.0]", "body.mp_flexion_deg"),
        ("[physics]\ncontrol_dt_s = nan", "physics.control_dt_s"),
        // Issue 13: steps the accuracy study does not cover are refused, not simulated.
        ("[physics]\ncontrol_dt_s = 0.3", "physics.control_dt_s"),
        ("[physics]\ncontrol_dt_s = 0.015\nsteps_per_control = 1", "physics.steps_per_control"),
        ("[physics]\ncontrol_dt_s = 0.0001", "physics.control_dt_s"),
        ("[physics]\nsteps_per_control = 100", "physics.steps_per_control"),
        ("[physics]\npgs_iterations = 100000", "physics.pgs_iterations"),
        ("[hand]\nservo_damping_nms = -1.0", "hand.servo_damping_nms"),
        ("[muscle]\nviscosity = inf", "muscle.viscosity"),
        ("[arm]\nactuator = \"spring\"", "arm.actuator"),
        ("[evolution]\npopulation = 0", "evolution.population"),
        ("[network]\nrecurrent = 1", "network.recurrent"),
        ("[analysis]\nposition_grid = [0, 6]", "analysis.position_grid[0]"),
        ("[analysis]\nposition_x_m = [0.4, 0.2]", "analysis.position_x_m"),
        // Issue 13: sizes are bounded, products checked, weights kept finite.
        ("[trials]\ngrasp_weight = 1e308", "trials.grasp_weight = 1e308: must be in"),
        ("[trials]\nreach_coefficient_per_cm = 1e300", "trials.reach_coefficient_per_cm"),
        ("[trials]\nsteps = 1000000000000\nscore_from_step = 1", "trials.steps"),
        ("[network]\ninternal = 1000000", "network.internal"),
        ("[evolution]\nreplications = 1000000000", "evolution.replications"),
        (
            "[evolution]\ntrial_order = \"weakest\"",
            "evolution.trial_order: unknown variant `weakest`, expected `trial` or \
             `parent_weakest_first`",
        ),
        ("[analysis]\nposition_grid = [100000, 100000]", "analysis.position_grid[0]"),
        ("[analysis]\nposition_grid = [1000, 1000]", "analysis.position_grid"),
        ("[network]\nweight_range = 1e308", "network.weight_range = 1e308: must be in"),
        // Issue 25 U1: extra elements of fixed-size arrays are refused, not dropped.
        (
            "[scene]\nobject_xy_m = [0.25, 0.1, 99.0]",
            "scene.object_xy_m = an array of 3 elements: must have exactly 2 elements",
        ),
        ("[scene]\nobject_xy_m = [0.25, 0.1, \"junk\"]", "scene.object_xy_m"),
        ("[analysis]\nposition_grid = [10, 6, 1]", "analysis.position_grid"),
        ("[arm]\ntorque_scale_nm = [1, 1, 1, 1, 1, 1, 1, 1]", "arm.torque_scale_nm"),
        (
            "[body]\narm_ranges_deg = [[-140.0, 60.0, 5.0], [-90.0, 90.0], [-60.0, 90.0], \
             [-170.0, 0.0], [-90.0, 90.0], [-30.0, 30.0], [-90.0, 90.0]]",
            "body.arm_ranges_deg[0]",
        ),
        ("[analysis]\nposition_x_m = [1e300, 1e308]", "analysis.position_x_m"),
        ("[analysis]\nposition_y_m = [-20.0, 0.0]", "analysis.position_y_m"),
    ] {
        let m = Config::from_toml(text).unwrap_err().to_string();
        assert!(m.contains(key), "{text}: {m}");
        assert!(!m.contains('\n'), "{m}");
    }
}

/// The dotted keys of a TOML table, down to the sections' keys.
fn section_keys(value: &toml::Value) -> Vec<String> {
    let mut out = Vec::new();
    for (section, table) in value.as_table().unwrap() {
        for key in table.as_table().unwrap().keys() {
            out.push(format!("{section}.{key}"));
        }
    }
    out.sort();
    out
}

#[test]
fn the_schema_lists_every_key_of_the_config_and_no_other() {
    let mut cfg = Config::default();
    cfg.scene.test_object = Some(ObjectSpec::new("cube", ShapeKind::Box, &[0.04; 3]));
    let held = section_keys(&toml::Value::try_from(&cfg).unwrap());
    let mut listed: Vec<String> = SCHEMA[..SCHEMA.len() - 1]
        .iter()
        .flat_map(|s| s.fields.iter().map(move |f| format!("{}.{}", s.name, f.name)))
        .collect();
    listed.sort();
    assert_eq!(held, listed);
    let object = toml::Value::try_from(cfg.scene.test_object.unwrap()).unwrap();
    let mut names: Vec<&str> = object.as_table().unwrap().keys().map(|k| k.as_str()).collect();
    names.sort();
    let mut spec: Vec<&str> = scene::OBJECT_SPEC.fields.iter().map(|f| f.name).collect();
    spec.sort();
    assert_eq!(names, spec);
}

/// A value of the kind of `like` (an integer or a float, or an array of them, nested like
/// it) that `allowed` refuses, or `None` where no such value exists in TOML.
fn refused(allowed: Allowed, like: &toml::Value) -> Option<toml::Value> {
    use toml::Value::{Array, Float, Integer};
    if let Array(items) = like {
        if let (Allowed::OrderedWithin(_, hi), 2) = (allowed, items.len()) {
            return Some(Array(vec![Float(hi + 1.0), Float(hi + 2.0)]));
        }
        let items: Option<Vec<_>> = items.iter().map(|v| refused(allowed, v)).collect();
        return items.map(Array);
    }
    match (allowed, like) {
        (Allowed::Int(_, hi), Integer(_)) if hi < i64::MAX as u64 => Some(Integer(hi as i64 + 1)),
        (Allowed::Int(lo, _) | Allowed::IntAtLeast(lo), Integer(_)) if lo > 0 => {
            Some(Integer(lo as i64 - 1))
        }
        (Allowed::Positive | Allowed::PositiveAtMost(_), Float(_)) => Some(Float(0.0)),
        (Allowed::NonNegative | Allowed::NonNegativeAtMost(_), Float(_)) => Some(Float(-1.0)),
        (Allowed::Within(lo, hi), Float(_)) => Some(Float(hi + (hi - lo) + 1.0)),
        _ => None,
    }
}

#[test]
fn every_bound_the_schema_documents_is_the_one_validation_checks() {
    let defaults = toml::Value::try_from(Config::default()).unwrap();
    let mut checked = 0;
    for section in &SCHEMA[..SCHEMA.len() - 1] {
        for f in section.fields {
            let Some(like) = defaults[section.name].get(f.name) else { continue };
            let Some(bad) = refused(f.allowed, like) else { continue };
            let mut doc = toml::Table::new();
            let mut table = toml::Table::new();
            table.insert(f.name.into(), bad.clone());
            doc.insert(section.name.into(), toml::Value::Table(table));
            let text = toml::to_string(&doc).unwrap();
            let key = format!("{}.{}", section.name, f.name);
            let m = Config::from_toml(&text).expect_err(&text).to_string();
            assert!(m.starts_with(&key), "{text}: {m}");
            checked += 1;
        }
    }
    assert!(checked > 60, "{checked}");
    // The upper ends are where the schema says, too.
    for (text, key) in [
        ("[scene]\ntable_half_extents_m = [10.0, 10.0]", ""),
        ("[scene]\ntable_half_extents_m = [10.001, 1.0]", "scene.table_half_extents_m"),
        ("[network]\ninternal = 1000", ""),
        ("[physics]\nprediction_distance_m = 0.1", ""),
        ("[physics]\nprediction_distance_m = 0.11", "physics.prediction_distance_m"),
    ] {
        match Config::from_toml(text) {
            Ok(_) => assert!(key.is_empty(), "{text} was accepted"),
            Err(e) => assert!(!key.is_empty() && e.to_string().starts_with(key), "{text}: {e}"),
        }
    }
}

#[test]
fn the_schema_gives_every_key_a_unit_default_range_and_meaning() {
    let keys = schema();
    assert!(keys.len() > 90, "{}", keys.len());
    for k in &keys {
        assert!(!k.meaning.is_empty() && !k.allowed.is_empty(), "{k:?}");
        assert!(k.section == "object" || !k.default.is_empty(), "{k:?}");
    }
    let dt = keys.iter().find(|k| k.section == "physics" && k.name == "control_dt_s").unwrap();
    assert_eq!((dt.unit, dt.default.as_str()), ("s", "0.01"));
    assert!(dt.allowed.starts_with("[0.001, 0.02]"), "{}", dt.allowed);
    let size = keys.iter().find(|k| k.section == "object" && k.name == "size_m").unwrap();
    assert!(size.meaning.contains("cylinder (upright): [radius, full height]"), "{size:?}");
}

#[test]
fn scene_sizes_and_positions_near_the_largest_float_are_refused_naming_the_key() {
    for key in ["table_half_extents_m", "table_centre_xy_m", "object_xy_m"] {
        let text = format!("[scene]\n{key} = [1e308, 1e308]");
        let m = Config::from_toml(&text).unwrap_err().to_string();
        assert!(m.starts_with(&format!("scene.{key} = 1e308: must be in")), "{m}");
    }
}

#[test]
fn a_population_whose_genomes_exceed_2_gib_is_refused_naming_both_keys() {
    let text = "[network]\ninternal = 1000\n[evolution]\npopulation = 1000\nparents = 200\n";
    let m = Config::from_toml(text).unwrap_err().to_string();
    assert!(m.starts_with("evolution.population = 1000: "), "{m}");
    assert!(m.contains("network.internal") && m.contains("2 GiB"), "{m}");
    let n = Config::from_toml("[network]\ninternal = 1000").unwrap().network.n_params();
    let most = max_genomes(n);
    assert!(most * n * 8 <= MAX_BATCH_BYTES && (most + 1) * n * 8 > MAX_BATCH_BYTES);
    let at = format!("[network]\ninternal = 1000\n[evolution]\npopulation = {most}\n");
    let m = Config::from_toml(&format!("{at}parents = 1\ncopies_per_parent = {most}"));
    assert!(m.is_ok(), "{m:?}");
}

#[test]
fn the_genomes_that_fit_are_none_for_a_genome_too_long_for_8_bytes_a_gene() {
    // 8 x n_params overflows from 2^61 genes on: no genome fits, never a wrapped product.
    for n in [1usize << 61, (1 << 61) + 1, 1 << 62, usize::MAX] {
        assert_eq!(max_genomes(n), 0, "{n}");
    }
    for n in [0usize, 1, 381, 1 << 20] {
        assert_eq!(max_genomes(n), MAX_BATCH_BYTES / (8 * n.max(1)), "{n}");
    }
}

#[test]
fn the_genome_length_of_a_topology_is_the_networks() {
    for text in ["", "[network]\ninternal = 1000", "[network]\nrecurrent = false\ninternal = 7"] {
        let cfg = Config::from_toml(text).unwrap();
        let net = crate::network::Network::new(&cfg.network).unwrap();
        assert_eq!(cfg.network.n_params(), net.n_params(), "{text}");
    }
    assert_eq!(Config::default().network.n_params(), 381);
}

#[test]
fn a_retired_key_at_its_kept_value_is_dropped_and_at_any_other_refused_by_name() {
    for r in &RETIRED {
        let kept = match r.kept {
            Kept::Str(v) => format!("\"{v}\""),
            Kept::Bool(v) => v.to_string(),
            Kept::Int(v) => v.to_string(),
            Kept::Float(v) => format!("{v:e}"),
        };
        let text = format!("[{}]\n{} = {kept}\n[trials]\ncount = 2\n", r.section, r.key);
        let cfg = Config::from_toml(&text).unwrap_or_else(|e| panic!("{text}: {e}"));
        assert_eq!(cfg.trials.count, 2, "the rest of the document still counts");
        assert!(!cfg.to_toml().contains(r.key), "{} is still written", r.key);
        let other = match r.kept {
            Kept::Str(_) => "\"split\"".to_string(),
            Kept::Bool(v) => (!v).to_string(),
            Kept::Int(v) => (v + 1).to_string(),
            Kept::Float(v) => (v * 2.0).to_string(),
        };
        let text = format!("[{}]\n{} = {other}\n", r.section, r.key);
        let m = Config::from_toml(&text).unwrap_err().to_string();
        let key = format!("{}.{} = {other}: retired; only ", r.section, r.key);
        assert!(m.starts_with(&key) && m.ends_with("remove the key"), "{m}");
        assert!(!m.contains('\n'), "{m}");
    }
}

#[test]
fn the_campaigns_saved_config_with_every_retired_key_loads_as_the_defaults_it_ran_with() {
    let saved = include_str!("../../../../results/paper/config.toml");
    for r in &RETIRED {
        assert!(saved.contains(&format!("\n{} = ", r.key)), "{} is not in the saved config", r.key);
    }
    let cfg = Config::from_toml(saved).unwrap();
    let resolved = Config::from_toml(&cfg.to_toml()).unwrap();
    assert_eq!(cfg, resolved);
    assert_eq!(cfg.physics, PhysicsConfig::default());
}
