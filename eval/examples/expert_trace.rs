//! Runs the scripted expert on one episode and prints its phase timeline (where each phase began, the grip
//! site, the picked object's position, the gripper width), for debugging the expert.
//!
//! ```text
//! cargo run --release -p probeact-eval --example expert_trace -- libero_spatial 0 0
//! cargo run --release -p probeact-eval --example expert_trace -- libero_10 8 0 shape=moka_pot_1
//! ```

use probeact_eval::episode::{episode_seed, run_episode, EpisodeConfig};
use probeact_eval::policy::expert::{Phase, ScriptedExpert};
use probeact_eval::policy::{Observation, Policy, PolicyOutput, Privileged};
use probeact_eval::PolicyError;
use probeact_sim_libero::{DataPaths, Env, EnvConfig, Suite};

struct Traced {
    inner: ScriptedExpert,
    last: Option<Phase>,
    step: usize,
    all: bool,
}

impl Policy for Traced {
    fn act(&mut self, obs: &Observation<'_>) -> Result<PolicyOutput, PolicyError> {
        self.inner.act(obs)
    }

    fn act_privileged(
        &mut self,
        obs: &Observation<'_>,
        world: &dyn Privileged,
    ) -> Result<PolicyOutput, PolicyError> {
        let out = self.inner.act_privileged(obs, world)?;
        let phase = self.inner.phase();
        let Some(env) = world.as_any().downcast_ref::<Env>() else {
            return Ok(out);
        };
        let state = env.observation();
        // `SHAPE_AT=STEP:NAME` prints the collision boxes of instance NAME at action STEP.
        if let Some((at, name)) = std::env::var("SHAPE_AT").ok().and_then(|v| {
            v.split_once(':')
                .map(|(a, n)| (a.parse::<usize>().ok(), n.to_string()))
        }) {
            if at == Some(self.step) {
                if let Ok(s) = probeact_eval::policy::expert::scene::instance(env, &name) {
                    for b in &s.shape.boxes {
                        println!(
                            "  {name} centre {:.4?} half {:.4?} rot {:.3?}",
                            b.center, b.half, b.rot
                        );
                    }
                }
            }
        }
        if self.last != Some(phase) || self.all {
            if self.all {
                println!("     q {:.3?}", state.arm_qpos);
                {
                    let m = env.model();
                    let name = |g: i32| {
                        usize::try_from(g)
                            .ok()
                            .and_then(|g| {
                                m.id_to_name(mujoco_rs::prelude::MjtObjBase::mjOBJ_GEOM, g)
                            })
                            .unwrap_or("?")
                            .to_string()
                    };
                    for c in env.data().contact() {
                        let (a, b) = (name(c.geom1), name(c.geom2));
                        if a.contains("robot")
                            || a.contains("gripper")
                            || b.contains("robot")
                            || b.contains("gripper")
                        {
                            println!("     contact {a} {b}");
                        }
                    }
                }
            }
            let objs: Vec<String> = state
                .objects
                .iter()
                .take(3)
                .map(|(k, v)| format!("{k}=({:.3},{:.3},{:.3})", v[0], v[1], v[2]))
                .collect();
            println!(
                "{:>4} {:?} skill {} ee ({:.3},{:.3},{:.3}) width {:.4} {}",
                self.step,
                phase,
                self.inner.skill_index(),
                state.eef_pos[0],
                state.eef_pos[1],
                state.eef_pos[2],
                state.gripper_width,
                objs.join(" ")
            );
            if phase == Phase::Approach {
                println!("     grasp {:?}", self.inner.grasp());
            }
            self.last = Some(phase);
        }
        self.step += 1;
        Ok(out)
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.last = None;
        self.step = 0;
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (suite, task, init) = match args.as_slice() {
        [_, s, t, i, ..] => (Suite::from_name(s)?, t.clone(), i.parse::<usize>()?),
        _ => return Err("usage: expert_trace SUITE TASK INIT [all]".into()),
    };
    let mut env = Env::new(&DataPaths::from_env(), suite, &task, EnvConfig::default())?;
    if let Some(name) = args.get(4).and_then(|a| a.strip_prefix("shape=")) {
        // The collision boxes of one instance after the reset (`shape=moka_pot_1`).
        let seed = episode_seed(7, env.task.index, init);
        env.reset(init, seed)?;
        let s = probeact_eval::policy::expert::scene::instance(&env, name)?;
        println!("{name} at {:.3?}", s.pos);
        for b in &s.shape.boxes {
            println!(
                "  centre {:.4?} half {:.4?} rot {:.4?}",
                b.center, b.half, b.rot
            );
        }
        return Ok(());
    }
    let all = args.get(4).is_some_and(|a| a == "all");
    let mut p = Traced {
        inner: ScriptedExpert::default(),
        last: None,
        step: 0,
        all,
    };
    let seed = episode_seed(7, env.task.index, init);
    let o = run_episode(
        &mut env,
        &mut p,
        init,
        seed,
        &EpisodeConfig::default(),
        |_, _| {},
    )?;
    println!(
        "{} success {} steps {}",
        env.task.language, o.success, o.steps
    );
    for (a, holds) in env.goal_atoms().iter().zip(env.atoms()) {
        println!("  goal {a}: {holds}");
    }
    for (k, v) in env.observation().objects {
        println!("  {k} ({:.3},{:.3},{:.3})", v[0], v[1], v[2]);
    }
    Ok(())
}
