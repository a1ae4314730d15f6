//! One trial of the evaluation protocol (paper, "The adaptive process"; SPEC.md section 6):
//! reset the world to the trial's posture and object, then for each 10 ms control step
//! sense -> network -> act -> physics, and accumulate the fitness terms of eq. 3.
//!
//! # Order inside a control step
//!
//! 1. **Sense** the state left by the previous step (after a reset: the start posture, no
//!    contacts): vision, proprioception and the touch counts of the last physics step.
//! 2. **Think**: one network update ([`Network::step`]).
//! 3. **Act**: the 14 arm motor outputs are muscle activations; the hand motor outputs
//!    `o` in [0, 1] become the hand's control variables `theta = -90 deg * o` (0 open,
//!    1 closed). Then the world advances one control period.
//! 4. **Score** the new state: from step `score_from_step` on, add
//!    `1 / (1 + 0.25 * dist_cm) + 500 * grasp` (eq. 3), where `dist_cm` is the distance from
//!    the hand's barycentre to the object and `grasp` is 1 when the object touches the hand,
//!    touches no table and its lowest point is at least `grasp_min_height_m` above the table.
//!
//! A trial whose state stops being finite ends at once with zero fitness and `diverged`.
//!
//! # A hold or a flick
//!
//! `grasp_steps` alone cannot tell an object held in the hand from one flicked up for a few
//! steps, so the outcome also has the longest run of consecutive grasp steps (scored steps,
//! like `grasp_steps`), whether the object is grasped at the last step, and `held`: a run of
//! at least [`HELD_MIN_RUN_STEPS`] and grasped at the last step ([`is_held`]).

use std::f64::consts::FRAC_PI_2;

use crate::body::N_DOFS;
use crate::config::{Config, GraspRule, ObjectKind, ObjectSpec};
use crate::network::{Network, N_MOTORS, N_SENSORS};
use crate::sensors;
use crate::world::{ArmCommand, ContactReadings, World, N_TOUCH};

/// Consecutive grasp steps a trial needs (with a grasp at its last step) to count as `held`:
/// 100 steps, 1 s, half the paper's 200 scored steps. "Held" = at least 100 consecutive
/// scored grasp steps and grasped at step 400 (the last). A reporting threshold, not a
/// config key: it never enters the fitness (SPEC.md section 6, decision).
pub const HELD_MIN_RUN_STEPS: u32 = 100;

/// Whether a trial with this longest grasp run and this grasp state at its last step held
/// the object: `longest_grasp_run >= HELD_MIN_RUN_STEPS && grasped_at_end`.
#[inline]
pub fn is_held(longest_grasp_run: u32, grasped_at_end: bool) -> bool {
    longest_grasp_run >= HELD_MIN_RUN_STEPS && grasped_at_end
}

/// Runs of consecutive grasp steps, fed one step at a time: two counters, no allocation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GraspRuns {
    current: u32,
    longest: u32,
}

impl GraspRuns {
    /// Adds one step: a grasp extends the current run, anything else ends it.
    #[inline]
    pub fn push(&mut self, grasp: bool) {
        if grasp {
            self.current += 1;
            self.longest = self.longest.max(self.current);
        } else {
            self.current = 0;
        }
    }

    /// The longest run so far, steps.
    pub fn longest(&self) -> u32 {
        self.longest
    }

    /// The run that ends at the last step pushed (0 if that step had no grasp), steps.
    pub fn current(&self) -> u32 {
        self.current
    }
}

/// What one trial produced.
///
/// A trial stopped early by [`run_trial_bounded`] has in every field but `fitness` what it
/// had reached when it stopped (its runs, last grasp and closest approach so far). A diverged
/// trial has the [`Default`] outcome with `diverged` set (`min_distance_m` infinite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialOutcome {
    /// This trial's share of the normalised fitness F (eq. 3): its score divided by
    /// `n_trials * scored_steps * (1 + grasp_weight)`. Summing over the trials gives F.
    pub fitness: f64,
    /// Sum over the scored steps of the reach term `1 / (1 + 0.25 * dist_cm)`.
    pub reach: f64,
    /// Scored steps in which the object was grasped.
    pub grasp_steps: u32,
    /// The longest run of consecutive scored steps in which the object was grasped.
    pub longest_grasp_run: u32,
    /// The first control step (0-based, scored or not) in which the object was grasped.
    pub first_grasp_step: Option<u32>,
    /// The object was grasped at the last step (step `trials.steps`, 400 in the paper).
    pub grasped_at_end: bool,
    /// The object was held: [`is_held`] of `longest_grasp_run` and `grasped_at_end`.
    pub held: bool,
    /// The closest the hand's barycentre came to the object over all steps of the trial
    /// (scored or not), m; infinite if no step was simulated.
    pub min_distance_m: f64,
    /// Height of the object's lowest point above the table top at the end, m.
    pub final_height_m: f64,
    /// The object ended below the table top (it fell off the table).
    pub fell: bool,
    /// The simulation stopped being finite; the trial's fitness is 0.
    pub diverged: bool,
}

impl Default for TrialOutcome {
    /// No step simulated: zero scores, no grasp, an infinite closest approach.
    fn default() -> Self {
        Self {
            fitness: 0.0,
            reach: 0.0,
            grasp_steps: 0,
            longest_grasp_run: 0,
            first_grasp_step: None,
            grasped_at_end: false,
            held: false,
            min_distance_m: f64::INFINITY,
            final_height_m: 0.0,
            fell: false,
            diverged: false,
        }
    }
}

/// How one [`TrialOutcome`] field is read: as a number, a count or a flag.
#[derive(Debug, Clone, Copy)]
pub enum OutcomeGetter {
    /// A float64 field.
    Float(fn(&TrialOutcome) -> f64),
    /// An integer field (`first_grasp_step` is -1 for a trial with no grasp).
    Int(fn(&TrialOutcome) -> i64),
    /// A bool field.
    Bool(fn(&TrialOutcome) -> bool),
}

/// One field of [`TrialOutcome`] as the bindings export it.
#[derive(Debug, Clone, Copy)]
pub struct OutcomeField {
    /// The key of its array (the struct field's name).
    pub name: &'static str,
    /// How to read it.
    pub get: OutcomeGetter,
}

/// Every field of [`TrialOutcome`], in the struct's order: the one list the bindings build
/// their arrays from and export (`OUTCOME_FIELDS`), so that no field list is restated.
pub const OUTCOME_FIELDS: [OutcomeField; 11] = {
    use OutcomeGetter::{Bool, Float, Int};
    const fn f(name: &'static str, get: OutcomeGetter) -> OutcomeField {
        OutcomeField { name, get }
    }
    [
        f("fitness", Float(|o| o.fitness)),
        f("reach", Float(|o| o.reach)),
        f("grasp_steps", Int(|o| i64::from(o.grasp_steps))),
        f("longest_grasp_run", Int(|o| i64::from(o.longest_grasp_run))),
        f("first_grasp_step", Int(|o| o.first_grasp_step.map_or(-1, i64::from))),
        f("grasped_at_end", Bool(|o| o.grasped_at_end)),
        f("held", Bool(|o| o.held)),
        f("min_distance_m", Float(|o| o.min_distance_m)),
        f("final_height_m", Float(|o| o.final_height_m)),
        f("fell", Bool(|o| o.fell)),
        f("diverged", Bool(|o| o.diverged)),
    ]
};

/// Every control step of one trial, for analysis and replay. Arrays are step-major.
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// Number of control steps recorded.
    pub steps: usize,
    /// The trial's outcome.
    pub outcome: TrialOutcome,
    /// Names of the 27 links, the order of `joint_angles` and `link_poses`.
    pub link_names: Vec<String>,
    /// Time at the end of each step, s.
    pub time_s: Vec<f64>,
    /// Joint angles, steps x 27, rad.
    pub joint_angles: Vec<f64>,
    /// Link poses, steps x 27 x 7 (x y z qx qy qz qw), m.
    pub link_poses: Vec<f64>,
    /// Object pose, steps x 7.
    pub object_pose: Vec<f64>,
    /// Sensor values the network read at each step, steps x 21.
    pub sensors: Vec<f64>,
    /// Motor outputs of each step, steps x 16.
    pub motors: Vec<f64>,
    /// Contact points per touch part after each step, steps x 6.
    pub contacts: Vec<u32>,
    /// The points of `contacts` with the table, steps x 6.
    pub table_contacts: Vec<u32>,
    /// The points of `contacts` with the object, steps x 6.
    pub object_contacts: Vec<u32>,
    /// Whether the object touched the table after each step.
    pub object_table: Vec<bool>,
    /// Distance from the hand's barycentre to the object after each step, m.
    pub distance_m: Vec<f64>,
    /// Whether the object was grasped after each step.
    pub grasp: Vec<bool>,
}

fn push_pose(out: &mut Vec<f64>, p: &rapier::prelude::Pose) {
    let t = p.translation;
    let r = p.rotation;
    out.extend_from_slice(&[t.x, t.y, t.z, r.x, r.y, r.z, r.w]);
}

/// The training object of trial `index`: `trials.objects` cycled (the paper's sphere,
/// cylinder, sphere, ...). The one home of that rule.
pub fn trial_kind(cfg: &Config, index: usize) -> ObjectKind {
    let objects = &cfg.trials.objects;
    objects[index % objects.len()]
}

/// The posture (degrees) and object of trial `index`: posture `index` and
/// [`trial_kind`], as the scene's [`trial_object`](crate::config::SceneConfig::trial_object).
pub fn trial_setup(cfg: &Config, index: usize) -> ([f64; 7], ObjectSpec) {
    let t = &cfg.trials;
    (t.postures_deg[index % t.postures_deg.len()], cfg.scene.trial_object(trial_kind(cfg, index)))
}

/// The normaliser of eq. 3: the score of a perfect evaluation (SPEC.md: 1803600 for the
/// paper's 18 trials x 200 scored steps x 501).
pub fn fitness_norm(cfg: &Config) -> f64 {
    let t = &cfg.trials;
    t.count as f64 * t.steps.saturating_sub(t.score_from_step) as f64 * (1.0 + t.grasp_weight)
}

/// The reach term of eq. 3 for a hand-object distance in metres.
#[inline]
pub fn reach_term(dist_m: f64, coefficient_per_cm: f64) -> f64 {
    1.0 / (1.0 + coefficient_per_cm * dist_m * 100.0)
}

/// Whether the object counts as grasped (SPEC.md section 6, decision): it touches the hand,
/// touches no table, its lowest point is at least `trials.grasp_min_height_m` above the
/// table and, with `trials.grasp_rule = "with_hand"`, its centre of mass moves at most
/// `trials.grasp_max_slip_m_s` relative to the hand's barycentre.
#[inline]
pub fn is_grasp(world: &World, c: &ContactReadings, cfg: &Config) -> bool {
    let t = &cfg.trials;
    let lifted = c.object_hand
        && !c.object_table
        && world.object_bottom_z() >= cfg.scene.table_top_z_m + t.grasp_min_height_m;
    lifted
        && match t.grasp_rule {
            GraspRule::Contact => true,
            GraspRule::WithHand => {
                (world.object_velocity() - world.hand_barycentre_velocity()).length()
                    <= t.grasp_max_slip_m_s
            }
        }
}

/// What drives a trial's arm and hand: the evolved network, or a scripted controller
/// ([`crate::script::ScriptedGrasp`]). One trial loop ([`simulate`]) serves them all.
pub trait Controller {
    /// Called once per trial, after the world is reset.
    fn reset(&mut self) {}
    /// The arm command and the hand's control variables `theta` (thumb, fingers; rad) of the
    /// control step that starts at `t_s`, from the sensors `s`; `motors` receives the motor
    /// outputs (a controller without any leaves them 0).
    fn command(
        &mut self,
        t_s: f64,
        s: &[f64; N_SENSORS],
        motors: &mut [f64; N_MOTORS],
    ) -> (ArmCommand, [f64; 2]);
}

impl Controller for Network {
    fn reset(&mut self) {
        Network::reset(self);
    }

    /// Sensors in, 14 muscle activations and 2 hand variables out.
    fn command(
        &mut self,
        _t_s: f64,
        s: &[f64; N_SENSORS],
        m: &mut [f64; N_MOTORS],
    ) -> (ArmCommand, [f64; 2]) {
        self.step(s, m);
        let mut act = [0.0; 14];
        act.copy_from_slice(&m[..14]);
        // Hand motor 0 is the thumb, 1 the four fingers (network module docs).
        (ArmCommand::Muscles(act), [-FRAC_PI_2 * m[15], -FRAC_PI_2 * m[14]])
    }
}

/// What one control step left, as a [`StepObserver`] sees it.
pub struct StepRecord<'a> {
    /// The world after the step.
    pub world: &'a World,
    /// The sensor values the controller read before the step.
    pub sensors: &'a [f64; N_SENSORS],
    /// The controller's motor outputs of the step.
    pub motors: &'a [f64; N_MOTORS],
    /// The contacts after the step.
    pub contacts: &'a ContactReadings,
    /// Distance from the hand's barycentre to the object after the step, m.
    pub distance_m: f64,
    /// Whether the object counts as grasped after the step.
    pub grasp: bool,
}

/// Watches a trial step by step, after Rapier's `PhysicsHooks`: every method has a no-op
/// default, and `()` is the observer that watches nothing. A [`Trace`] records every step;
/// a [`StopRule`] ends a trial that can no longer matter.
pub trait StepObserver {
    /// Called once per trial, after the world is reset.
    fn start(&mut self, _world: &World) {}
    /// Before control step `step`, with the trial's score so far (eq. 3, not normalised):
    /// `Some(fitness)` ends the trial there with that fitness (an upper bound of its share).
    fn stop_before(&mut self, _step: usize, _score: f64, _cfg: &Config) -> Option<f64> {
        None
    }
    /// After control step `step` was simulated and scored.
    fn after_step(&mut self, _record: &StepRecord<'_>) {}
}

impl StepObserver for () {}

impl StepObserver for Trace {
    fn start(&mut self, world: &World) {
        *self = Trace {
            link_names: world.body.links.iter().map(|l| l.name.clone()).collect(),
            ..Trace::default()
        };
    }

    fn after_step(&mut self, r: &StepRecord<'_>) {
        let world = r.world;
        self.steps += 1;
        self.time_s.push(world.time_s());
        let mut q = [0.0; N_DOFS];
        world.joint_angles(&mut q);
        self.joint_angles.extend_from_slice(&q);
        for p in world.link_poses() {
            push_pose(&mut self.link_poses, &p);
        }
        push_pose(&mut self.object_pose, &world.object_pose());
        self.sensors.extend_from_slice(r.sensors);
        self.motors.extend_from_slice(r.motors);
        self.contacts.extend_from_slice(&r.contacts.counts[..N_TOUCH]);
        self.table_contacts.extend_from_slice(&r.contacts.table_counts[..N_TOUCH]);
        self.object_contacts.extend_from_slice(&r.contacts.object_counts[..N_TOUCH]);
        self.object_table.push(r.contacts.object_table);
        self.distance_m.push(r.distance_m);
        self.grasp.push(r.grasp);
    }
}

/// Runs trial `index` with `net` (parameters already set) in `world`, built from `cfg`,
/// optionally recording every step into `trace`.
pub fn run_trial(
    world: &mut World,
    net: &mut Network,
    cfg: &Config,
    index: usize,
    trace: Option<&mut Trace>,
) -> TrialOutcome {
    match trace {
        Some(trace) => simulate(world, net, cfg, index, trace).0,
        None => simulate(world, net, cfg, index, &mut ()).0,
    }
}

/// The most one trial can add to the normalised fitness F: every scored step at distance 0
/// with a grasp.
pub fn trial_max_fitness(cfg: &Config) -> f64 {
    1.0 / cfg.trials.count as f64
}

/// When a genome's evaluation may stop (exact early termination, `evolution.early_stop`).
#[derive(Debug, Clone, Copy)]
pub struct StopRule {
    /// The genome's fitness from the trials before this one.
    pub before: f64,
    /// The most the trials after this one can add.
    pub after_max: f64,
    /// Stop as soon as the genome's upper bound falls below this.
    pub bound: f64,
}

impl StepObserver for StopRule {
    /// Stops once `before` + this trial's score + the most its remaining steps could add
    /// + `after_max` is below `bound`.
    fn stop_before(&mut self, step: usize, score: f64, cfg: &Config) -> Option<f64> {
        let tc = &cfg.trials;
        let left = (tc.steps - step.max(tc.score_from_step)) as f64;
        let own = (score + left * (1.0 + tc.grasp_weight)) / fitness_norm(cfg);
        // The margin covers rounding in the sums still to come: a genome is stopped only if
        // it stays below the bound whatever it does.
        (self.before + own + self.after_max + 1e-12 < self.bound).then_some(own)
    }
}

/// [`run_trial`] that stops as soon as `before` + this trial's score + the most its remaining
/// steps could add + `after_max` is below `bound`. Returns the outcome and whether it stopped;
/// a stopped trial's `fitness` is that upper bound of its own share, not its score.
pub fn run_trial_bounded(
    world: &mut World,
    net: &mut Network,
    cfg: &Config,
    index: usize,
    mut rule: StopRule,
) -> (TrialOutcome, bool) {
    simulate(world, net, cfg, index, &mut rule)
}

/// The trial loop: trial `index` of `cfg` in `world`, driven by `controller` and watched by
/// `observer` (see the module docs for the order inside a step). Returns the outcome and
/// whether the observer stopped the trial early.
pub fn simulate(
    world: &mut World,
    controller: &mut impl Controller,
    cfg: &Config,
    index: usize,
    observer: &mut impl StepObserver,
) -> (TrialOutcome, bool) {
    let tc = &cfg.trials;
    let (posture, object) = trial_setup(cfg, index);
    world.reset(&object, &posture);
    controller.reset();
    let hand_dofs = sensors::hand_proprio_dofs(world);
    let mut q = [0.0; N_DOFS];
    let mut s = [0.0; N_SENSORS];
    let mut m = [0.0; N_MOTORS];
    let mut contacts = ContactReadings::default();
    let mut out = TrialOutcome::default();
    let mut runs = GraspRuns::default();
    let mut score = 0.0;
    observer.start(world);
    for step in 0..tc.steps {
        if let Some(bound) = observer.stop_before(step, score, cfg) {
            out.fitness = bound;
            return (out, true);
        }
        world.joint_angles(&mut q);
        sensors::read(world, &cfg.sensors, &hand_dofs, &q, &contacts, &mut s);
        let (command, theta) =
            controller.command(step as f64 * cfg.physics.control_dt_s, &s, &mut m);
        world.step_control(&command, theta);
        if !world.is_valid() {
            return (TrialOutcome { diverged: true, ..TrialOutcome::default() }, false);
        }
        contacts = world.contacts();
        let dist = (world.object_position() - world.hand_barycentre()).length();
        let grasp = is_grasp(world, &contacts, cfg);
        out.min_distance_m = out.min_distance_m.min(dist);
        out.grasped_at_end = grasp;
        if grasp && out.first_grasp_step.is_none() {
            out.first_grasp_step = Some(step as u32);
        }
        if step >= tc.score_from_step {
            let r = reach_term(dist, tc.reach_coefficient_per_cm);
            out.reach += r;
            if grasp {
                out.grasp_steps += 1;
            }
            runs.push(grasp);
            out.longest_grasp_run = runs.longest();
            score += r + if grasp { tc.grasp_weight } else { 0.0 };
        }
        out.held = is_held(out.longest_grasp_run, out.grasped_at_end);
        let record = StepRecord {
            world,
            sensors: &s,
            motors: &m,
            contacts: &contacts,
            distance_m: dist,
            grasp,
        };
        observer.after_step(&record);
    }
    let table = cfg.scene.table_top_z_m;
    out.final_height_m = world.object_bottom_z() - table;
    out.fell = world.object_position().z < table;
    out.fitness = score / fitness_norm(cfg);
    (out, false)
}

#[cfg(test)]
mod tests;
