//! `probeact collect-demos`: scripted-expert demonstrations in nominal scenes, both cameras rendered, written
//! episode by episode to a demonstration dataset ([`crate::policy::bc::dataset`]). Only successful episodes
//! are kept; a failed one is retried with a fresh layout draw, up to `--attempts` times per demonstration.
//!
//! Split (`shared/EXPERIMENT.md`): demonstration `d` of a task starts from a layout drawn around init state
//! `25 + d mod 25` ([`DEMO_TEMPLATES`]); init states `0..25` ([`EVAL_INITS`]) stay unseen for evaluation.

use super::Range;
use crate::episode::{episode_seed, run_episode, EpisodeConfig};
use crate::error::EvalError;
use crate::policy::bc::dataset::{DemoEpisode, DemoWriter, Frame};
use crate::policy::bc::demo_init::{demo_state, DemoInitConfig, DEMO_TEMPLATES, EVAL_INITS};
use crate::policy::expert::{ExpertConfig, ScriptedExpert};
use crate::policy::{cameras, Observation, Policy, PolicyError, PolicyOutput, Privileged};
use clap::Args;
use probeact_sim_libero::{CameraConfig, DataPaths, Env, EnvConfig, InitStates, Preset, Suite};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::{mpsc, Arc, Mutex};

/// Options of `collect-demos`.
#[derive(Debug, Clone, Args)]
pub struct CollectDemosArgs {
    /// Suite: libero_spatial, libero_object, libero_goal, libero_10, libero_90.
    #[arg(long)]
    pub suite: String,
    /// Task indices: `a..b` (end excluded), `a..=b`, or a comma list.
    #[arg(long, default_value = "0..10")]
    pub tasks: Range,
    /// Demonstrations per task (slots `0..demos`; see --slots).
    #[arg(long, default_value_t = 50)]
    pub demos: usize,
    /// Demonstration slots to collect instead of `0..demos` (`a..b`, `a..=b` or a comma list), so that one
    /// task's slots can be split between processes (e.g. `0..25` and `25..50`) and their datasets merged.
    #[arg(long)]
    pub slots: Option<Range>,
    /// Output folder (created; must not hold a dataset unless --resume).
    #[arg(long)]
    pub out: PathBuf,
    /// Add the missing demonstrations to an existing dataset.
    #[arg(long)]
    pub resume: bool,
    /// Image side, pixels (the policy's `image_size`).
    #[arg(long, default_value_t = 128)]
    pub image_size: u32,
    /// Render without multisampling (faster on software GL; not robosuite's images).
    #[arg(long)]
    pub fast_render: bool,
    /// Base seed of layouts and fixture placement.
    #[arg(long, default_value_t = 1000)]
    pub seed: u64,
    /// Largest object shift around the template, metres.
    #[arg(long, default_value_t = 0.01)]
    pub jitter: f64,
    /// Expert runs per demonstration before it is given up (each with a fresh layout).
    #[arg(long, default_value_t = 3)]
    pub attempts: usize,
    /// Policy actions per episode (default: the suite's limit).
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// Worker threads (each simulates and renders its own episodes).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Wraps the expert, keeping the observation and action of every step (the expert answers one action per
/// call; a longer chunk is cut to its first action so that every executed action has its own frame).
struct Recorder {
    inner: ScriptedExpert,
    frames: Vec<Frame>,
}

impl Policy for Recorder {
    fn act(&mut self, obs: &Observation<'_>) -> Result<PolicyOutput, PolicyError> {
        self.inner.act(obs)
    }

    fn act_privileged(
        &mut self,
        obs: &Observation<'_>,
        world: &dyn Privileged,
    ) -> Result<PolicyOutput, PolicyError> {
        let agentview = obs.require_image("collect-demos", cameras::AGENTVIEW)?;
        let eye_in_hand = obs.require_image("collect-demos", cameras::EYE_IN_HAND)?;
        let proprio = <[f64; 8]>::try_from(obs.proprio).map_err(|_| PolicyError::Shape {
            what: "proprio".into(),
            expected: "8 values".into(),
            got: obs.proprio.len(),
        })?;
        let mut out = self.inner.act_privileged(obs, world)?;
        out.actions.truncate(1);
        let a = out.actions.first().ok_or(PolicyError::Shape {
            what: "expert output".into(),
            expected: "one action".into(),
            got: 0,
        })?;
        let mut pixels = Vec::with_capacity(agentview.rgb.len() * 2);
        pixels.extend_from_slice(agentview.rgb);
        pixels.extend_from_slice(eye_in_hand.rgb);
        self.frames.push(Frame {
            proprio: proprio.map(|v| v as f32),
            action: a.map(|v| v as f32),
            images: pixels,
        });
        Ok(out)
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.frames.clear();
    }
}

/// One finished demonstration slot.
type Done = Result<(usize, usize, usize, Option<(DemoEpisode, Vec<Frame>)>), EvalError>;

fn one_demo(
    env: &mut Env,
    rec: &mut Recorder,
    templates: &InitStates,
    (task, demo): (usize, usize),
    args: &CollectDemosArgs,
    init_cfg: &DemoInitConfig,
) -> Done {
    let template = DEMO_TEMPLATES.start + demo % DEMO_TEMPLATES.len();
    let config = EpisodeConfig {
        max_steps: args.max_steps,
        ..EpisodeConfig::default()
    };
    for attempt in 0..args.attempts.max(1) {
        let seed = episode_seed(args.seed, task, demo) ^ ((attempt as u64) << 48);
        env.init_states = templates.clone();
        env.reset(template, seed)?;
        let row = demo_state(
            env,
            template,
            &mut ChaCha8Rng::seed_from_u64(seed),
            init_cfg,
        )?;
        env.init_states = InitStates::from_rows(templates.path.clone(), templates.width, row)?;
        let outcome = run_episode(env, rec, 0, seed, &config, |_, _| {})?;
        if outcome.success {
            let ep = DemoEpisode {
                suite: env.task.suite.name().into(),
                task,
                demo,
                template_init: template,
                seed,
                instruction: env.task.language.clone(),
                first_frame: 0,
                frames: 0,
            };
            return Ok((
                task,
                demo,
                attempt + 1,
                Some((ep, std::mem::take(&mut rec.frames))),
            ));
        }
    }
    Ok((task, demo, args.attempts.max(1), None))
}

/// Work items: up to [`GROUP`] consecutive slots of one task (a worker keeps its environment within one),
/// ordered slot-block-major, so a run stopped early leaves every task with about as many; slots already in
/// `have` are left out.
fn work_groups(
    tasks: &[usize],
    slots: &[usize],
    have: &HashSet<(usize, usize)>,
) -> Vec<Vec<(usize, usize)>> {
    let mut groups = Vec::new();
    for block in slots.chunks(GROUP) {
        for &t in tasks {
            let g: Vec<_> = block
                .iter()
                .map(|&d| (t, d))
                .filter(|s| !have.contains(s))
                .collect();
            if !g.is_empty() {
                groups.push(g);
            }
        }
    }
    groups
}

/// Slots per work item.
const GROUP: usize = 5;

/// Runs the collection; returns (demonstrations kept, slots given up).
pub fn run(args: &CollectDemosArgs) -> Result<(usize, usize), EvalError> {
    let suite = Suite::from_name(&args.suite)?;
    let meta = serde_json::json!({
        "command": std::env::args().collect::<Vec<_>>().join(" "),
        "suite": suite.name(),
        "seed": args.seed,
        "jitter_m": args.jitter,
        "split": format!("demonstration layouts drawn around init states {DEMO_TEMPLATES:?}; init states {EVAL_INITS:?} held out for evaluation"),
        "render": if args.fast_render { "fast" } else { "robosuite" },
        "expert": ExpertConfig::default(),
    });
    let mut writer = if args.resume {
        DemoWriter::resume(&args.out)?
    } else {
        DemoWriter::create(&args.out, args.image_size as usize, meta)?
    };
    if writer.header().image_size != args.image_size as usize {
        return Err(EvalError::Config {
            field: "image_size".into(),
            reason: format!("the dataset has {}² images", writer.header().image_size),
        });
    }
    let have: HashSet<(usize, usize)> =
        writer.episodes().iter().map(|e| (e.task, e.demo)).collect();
    let slots = args
        .slots
        .as_ref()
        .map_or_else(|| (0..args.demos).collect(), Range::values);
    let groups = work_groups(&args.tasks.values(), &slots, &have);
    let total: usize = groups.iter().map(Vec::len).sum();
    let bar = super::progress(total, "demos", args.quiet);
    let queue = Arc::new(Mutex::new(groups.into_iter()));
    let (tx, rx) = mpsc::channel::<Done>();
    let paths = DataPaths::from_env();
    let init_cfg = DemoInitConfig {
        jitter: args.jitter,
        ..DemoInitConfig::default()
    };
    let cams = CameraConfig {
        size: args.image_size,
        preset: if args.fast_render {
            Preset::Fast
        } else {
            Preset::Robosuite
        },
        ..CameraConfig::default()
    };
    let (kept, given_up) = std::thread::scope(|s| -> Result<(usize, usize), EvalError> {
        for _ in 0..args.jobs.max(1) {
            let (queue, tx, paths, init_cfg, cams) = (
                queue.clone(),
                tx.clone(),
                paths.clone(),
                init_cfg.clone(),
                cams.clone(),
            );
            s.spawn(move || {
                let mut env: Option<(Env, InitStates)> = None;
                let mut rec = Recorder {
                    inner: ScriptedExpert::new(ExpertConfig::default()),
                    frames: Vec::new(),
                };
                'work: loop {
                    let next = queue.lock().ok().and_then(|mut q| q.next());
                    let Some(group) = next else { break };
                    for (task, demo) in group {
                        let r = (|| {
                            if env.as_ref().is_none_or(|(e, _)| e.task.index != task) {
                                let mut e = Env::new(
                                    &paths,
                                    suite,
                                    &task.to_string(),
                                    EnvConfig::default(),
                                )?;
                                e.enable_cameras(cams.clone())?;
                                let t = e.init_states.clone();
                                env = Some((e, t));
                            }
                            let (e, t) = env.as_mut().ok_or(EvalError::Config {
                                field: "task".into(),
                                reason: "no environment".into(),
                            })?;
                            one_demo(e, &mut rec, t, (task, demo), args, &init_cfg)
                        })();
                        if tx.send(r).is_err() {
                            break 'work;
                        }
                    }
                }
            });
        }
        drop(tx);
        let (mut kept, mut given_up, mut runs) = (0usize, 0usize, 0usize);
        for r in rx {
            bar.inc(1);
            let (task, demo, tries, ep) = r?;
            runs += tries;
            match ep {
                Some((ep, frames)) => {
                    writer.append(ep, &frames)?;
                    kept += 1;
                }
                None => {
                    given_up += 1;
                    bar.println(format!(
                        "task {task} demo {demo}: no success in {tries} runs, skipped"
                    ));
                }
            }
            bar.set_message(format!("kept {kept}, {runs} expert runs"));
        }
        Ok((kept, given_up))
    })?;
    bar.finish_and_clear();
    let frames: usize = writer.episodes().iter().map(|e| e.frames).sum();
    println!(
        "{}: {kept} demonstrations added ({given_up} slots given up); the dataset now holds {} episodes, {frames} frames",
        args.out.display(),
        writer.episodes().len()
    );
    Ok((kept, given_up))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_groups_are_slot_blocks_across_tasks_without_the_slots_already_held() {
        let have: HashSet<_> = [(4, 26)].into_iter().collect();
        let slots: Vec<usize> = (25..37).collect();
        let g = work_groups(&[4, 9], &slots, &have);
        assert_eq!(g.len(), 6);
        assert_eq!(g[0], vec![(4, 25), (4, 27), (4, 28), (4, 29)]);
        assert_eq!(g[1], (25..30).map(|d| (9, d)).collect::<Vec<_>>());
        assert_eq!(g[4], vec![(4, 35), (4, 36)]);
        let all: usize = g.iter().map(Vec::len).sum();
        assert_eq!(all, 2 * 12 - 1);
        assert!(work_groups(&[1], &[3], &[(1, 3)].into_iter().collect()).is_empty());
    }
}
