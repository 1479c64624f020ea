//! The loop's protocol on a named stand-in world: a counter robot whose task succeeds after `goal` actions.

#![allow(clippy::unwrap_used)]

use super::*;
use crate::policy::ConstantPolicy;
use crate::{from_config, InterventionConfig};
use probeact_probe::FixedProbe;

/// Stand-in world: counts actions, records what it was sent, succeeds after `goal` non-wait actions.
struct Counter {
    sent: Vec<Action>,
    goal: usize,
    fail_at: Option<usize>,
    proprio: [f64; 1],
    instruction: &'static str,
}

#[derive(Debug)]
struct Refused;

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("refused")
    }
}

impl std::error::Error for Refused {}

impl Environment for Counter {
    type Error = Refused;

    fn observe(&self) -> Observation<'_> {
        Observation {
            images: Vec::new(),
            proprio: &self.proprio,
            ee: Point3::new(0.0, 0.0, 0.3),
            gripper_width: 0.08,
            instruction: self.instruction,
            step: 99,
        }
    }

    fn step(&mut self, a: &Action) -> Result<bool, Refused> {
        if self.fail_at == Some(self.sent.len()) {
            return Err(Refused);
        }
        self.sent.push(*a);
        let work = self.sent.iter().filter(|x| **x != WAIT_ACTION).count();
        Ok(work >= self.goal)
    }
}

fn counter(goal: usize) -> Counter {
    Counter {
        sent: Vec::new(),
        goal,
        fail_at: None,
        proprio: [0.0],
        instruction: "pick up the bowl and place it on the plate",
    }
}

/// Regression (issue 20): an instruction the parser cannot read made `subtasks_of` 0, an episode with nothing
/// to do; it falls back to one subtask, and the episode says why, as the benchmark record does.
#[test]
fn regression_an_unreadable_instruction_is_one_subtask_with_the_reason() {
    assert_eq!(
        plan_subtasks("pick up the bowl and place it on the plate"),
        (1, None)
    );
    assert_eq!(
        plan_subtasks("open the top drawer of the cabinet"),
        (0, None)
    );
    let (n, why) = plan_subtasks("");
    assert_eq!(n, 1);
    assert!(why.is_some_and(|w| !w.is_empty()));
    assert_eq!(subtasks_of("", None), 1);
    let mut env = Counter {
        instruction: "",
        ..counter(2)
    };
    let mut p = ConstantPolicy {
        chunk: vec![MOVE; 2],
    };
    let ep = run_episode(&mut env, &mut p, None, &EpisodeConfig::default(), &mut ());
    assert_eq!(ep.subtasks, 1);
    assert!(ep.plan_fallback.is_some());
    let mut env = counter(2);
    let ep = run_episode(&mut env, &mut p, None, &EpisodeConfig::default(), &mut ());
    assert_eq!((ep.subtasks, ep.plan_fallback), (1, None));
}

/// Counts queries and steps, and checks the step index the policy sees.
#[derive(Default)]
struct Seen {
    queries: Vec<usize>,
    steps: Vec<(usize, usize, usize)>,
}

impl<E> Observer<E> for Seen {
    fn on_query(&mut self, _: &E, obs: &Observation<'_>, _: &PolicyOutput) -> Result<(), BoxError> {
        self.queries.push(obs.step);
        Ok(())
    }

    fn on_step(&mut self, _: &mut E, v: &StepView<'_>) -> Result<(), BoxError> {
        self.steps.push((v.step, v.query, v.in_chunk));
        Ok(())
    }
}

const MOVE: Action = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];

#[test]
fn waits_then_executes_whole_chunks_until_the_step_limit() {
    let mut env = counter(usize::MAX);
    let mut p = ConstantPolicy {
        chunk: vec![MOVE; 3],
    };
    let config = EpisodeConfig {
        max_steps: 7,
        ..EpisodeConfig::default()
    };
    let mut seen = Seen::default();
    let ep = run_episode(&mut env, &mut p, None, &config, &mut seen);
    assert!(ep.error.is_none());
    assert_eq!((ep.success, ep.steps, ep.queries), (false, 7, 3));
    assert_eq!(
        env.sent.len(),
        10 + 7,
        "10 settling no-ops, then 7 policy actions"
    );
    assert!(env.sent[..10].iter().all(|a| *a == WAIT_ACTION));
    assert_eq!(
        seen.queries,
        vec![0, 3, 6],
        "the policy sees the step count, not the env's"
    );
    assert_eq!(seen.steps[4], (4, 1, 1));
}

#[test]
fn actions_per_query_cuts_the_chunk_and_success_stops_the_episode() {
    let mut env = counter(5);
    let mut p = ConstantPolicy {
        chunk: vec![MOVE; 8],
    };
    let config = EpisodeConfig {
        wait_actions: 0,
        max_steps: 100,
        actions_per_query: Some(2),
        ..EpisodeConfig::default()
    };
    let ep = run_episode(&mut env, &mut p, None, &config, &mut ());
    assert_eq!((ep.success, ep.steps, ep.queries), (true, 5, 3));
}

#[test]
fn errors_stop_the_episode_and_keep_the_counts() {
    let mut env = counter(usize::MAX);
    env.fail_at = Some(10 + 4);
    let mut p = ConstantPolicy {
        chunk: vec![MOVE; 2],
    };
    let config = EpisodeConfig {
        max_steps: 50,
        ..EpisodeConfig::default()
    };
    let ep = run_episode(&mut env, &mut p, None, &config, &mut ());
    assert_eq!(ep.steps, 4);
    assert!(matches!(ep.error, Some(LoopError::Env(_))));
    let mut empty = ConstantPolicy { chunk: Vec::new() };
    let ep = run_episode(&mut counter(1), &mut empty, None, &config, &mut ());
    assert!(matches!(
        ep.into_result(),
        Err(LoopError::Shape { got: 0, .. })
    ));
}

#[test]
fn the_probe_needs_the_layer_it_reads_and_the_oracle_needs_a_simulator() {
    let mut chain = from_config(FixedProbe::default(), &InterventionConfig::default(), 1).unwrap();
    let mut p = ConstantPolicy {
        chunk: vec![MOVE; 2],
    };
    let probe = EpisodeConfig {
        max_steps: 4,
        probe_layer: 3,
        ..EpisodeConfig::default()
    };
    let run = |chain: &mut dyn Chain, p: &mut ConstantPolicy, config: &EpisodeConfig| {
        run_episode(
            &mut counter(usize::MAX),
            p,
            Some(ChainRun {
                chain,
                execute: true,
            }),
            config,
            &mut (),
        )
    };
    let ep = run(&mut chain, &mut p, &probe);
    assert!(
        matches!(ep.error, Some(LoopError::Shape { got: 0, .. })),
        "{:?}",
        ep.error
    );
    let oracle = EpisodeConfig {
        perception: PerceptionSource::Oracle,
        ..probe
    };
    let ep = run(&mut chain, &mut p, &oracle);
    assert!(
        matches!(ep.error, Some(LoopError::MissingInput { .. })),
        "{:?}",
        ep.error
    );
}

#[test]
fn with_nothing_fired_the_chain_sends_the_policy_action_bit_for_bit() {
    for execute in [false, true] {
        let mut chain =
            from_config(FixedProbe::default(), &InterventionConfig::default(), 1).unwrap();
        let mut env = counter(usize::MAX);
        let p = ConstantPolicy {
            chunk: vec![[0.3, -0.2, 0.05, 0.01, 0.0, -0.01, -1.0]; 4],
        };
        // The probe (a fixed one that sees nothing) reads each query's hidden state; no failure can fire.
        let config = EpisodeConfig {
            max_steps: 12,
            ..EpisodeConfig::default()
        };
        let mut with_hidden = HiddenPolicy(p.clone());
        let ep = run_episode(
            &mut env,
            &mut with_hidden,
            Some(ChainRun {
                chain: &mut chain,
                execute,
            }),
            &config,
            &mut (),
        );
        assert!(ep.error.is_none(), "{:?}", ep.error);
        assert_eq!(env.sent.len(), 10 + 12);
        assert!(
            env.sent[10..].iter().all(|a| *a == p.chunk[0]),
            "execute = {execute}"
        );
    }
}

/// A constant policy that also returns one (meaningless) hidden state, so the probe has a frame to read.
struct HiddenPolicy(ConstantPolicy);

impl Policy for HiddenPolicy {
    fn act(&mut self, obs: &Observation<'_>) -> Result<PolicyOutput, PolicyError> {
        let mut out = self.0.act(obs)?;
        out.hidden.push(probeact_probe::HiddenState::new(
            1,
            1,
            vec![0.0],
            Default::default(),
        )?);
        Ok(out)
    }
}

/// A policy returning one hidden state recorded as layer 16 (as an OpenVLA-OFT server replying for
/// `--hidden_layer 16` does).
struct OneLayerPolicy(ConstantPolicy, u32);

impl Policy for OneLayerPolicy {
    fn act(&mut self, obs: &Observation<'_>) -> Result<PolicyOutput, PolicyError> {
        let mut out = self.0.act(obs)?;
        out.hidden.push(
            probeact_probe::HiddenState::new(1, 1, vec![0.0], Default::default())?
                .with_layer(self.1),
        );
        Ok(out)
    }
}

/// Regression: the probe's input was the `probe_layer`-th hidden state, so a policy (or server) that returns
/// only the probe's layer, recorded as such, failed with a shape error.
#[test]
fn regression_the_probe_reads_the_hidden_state_recorded_as_its_layer() {
    for (returned, wanted, ok) in [(16, 16, true), (16, 5, false)] {
        let mut chain =
            from_config(FixedProbe::default(), &InterventionConfig::default(), 1).unwrap();
        let mut env = counter(usize::MAX);
        let mut p = OneLayerPolicy(
            ConstantPolicy {
                chunk: vec![[0.1, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]; 4],
            },
            returned,
        );
        let config = EpisodeConfig {
            max_steps: 8,
            probe_layer: wanted,
            ..EpisodeConfig::default()
        };
        let ep = run_episode(
            &mut env,
            &mut p,
            Some(ChainRun {
                chain: &mut chain,
                execute: true,
            }),
            &config,
            &mut (),
        );
        assert_eq!(
            ep.error.is_none(),
            ok,
            "layer {returned} for {wanted}: {:?}",
            ep.error
        );
    }
}

#[test]
fn oracle_noise_has_the_stated_median_and_is_the_same_for_the_same_seed() {
    use rand::SeedableRng;
    let sigma = OracleNoise::sigma_for_median(0.0366);
    let normal = rand_distr::Normal::new(0.0, sigma).unwrap();
    let draw = |seed| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        corrupt(vec![Point3::origin(); 4000], &mut rng, &normal)
    };
    let a = draw(7);
    assert_eq!(a, draw(7), "one seed, one draw (both arms of a pair)");
    assert_ne!(a, draw(8));
    let mut norms: Vec<f64> = a.iter().map(|p| p.coords.norm()).collect();
    norms.sort_by(f64::total_cmp);
    let median = norms[norms.len() / 2];
    assert!(
        (median - 0.0366).abs() < 0.0366 * 0.05,
        "median error {median} m, wanted 0.0366 m ± 5 %"
    );
}

#[test]
fn a_non_finite_oracle_noise_is_a_config_error_naming_the_field() {
    let mut env = counter(usize::MAX);
    let mut p = ConstantPolicy {
        chunk: vec![MOVE; 2],
    };
    for sigma in [f64::NAN, -0.01, f64::INFINITY] {
        let config = EpisodeConfig {
            max_steps: 5,
            oracle_noise: Some(OracleNoise {
                sigma_m: sigma,
                seed: 1,
            }),
            ..EpisodeConfig::default()
        };
        let ep = run_episode(&mut env, &mut p, None, &config, &mut ());
        match ep.error {
            Some(LoopError::Config { field, .. }) => assert_eq!(field, "oracle_noise.sigma_m"),
            other => panic!("sigma {sigma}: {other:?}"),
        }
    }
}
