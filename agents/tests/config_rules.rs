//! Config rules that keep a run honest: NSAC needs two or more Monte-Carlo draws, the final score's
//! window and how many evaluations it averages, and the visual presets' protocol.

use nspg_agents::algo::Algo;
use nspg_agents::config::resolve_config;

fn with(algo: Algo, task: &str, sets: &[&str]) -> nspg_agents::Result<nspg_agents::config::RunConfig> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    resolve_config(algo, task, None, &sets)
}

#[test]
fn nsac_needs_two_draws_and_the_others_do_not_read_them() {
    let e = with(Algo::Nsac, "hopper-medium-v2", &["agent.nsac.mc_samples=1"]).expect_err("one draw");
    assert!(format!("{e:#}").contains("agent.nsac.mc_samples = 1: NSAC needs at least 2 draws"), "{e:#}");
    assert!(with(Algo::Nsac, "hopper-medium-v2", &["agent.nsac.mc_samples=2"]).is_ok());
    // BC and DAC never read it.
    assert!(with(Algo::Bc, "hopper-medium-v2", &["agent.nsac.mc_samples=1"]).is_ok());
    assert!(with(Algo::Dac, "hopper-medium-v2", &["agent.nsac.mc_samples=0"]).is_err(), "0 is never a count");
}

#[test]
fn the_final_window_counts_its_evaluations_and_warns_below_three() {
    let count = |steps: i64, every: i64, window: i64| {
        let cfg = with(
            Algo::Bc,
            "hopper-medium-v2",
            &[&format!("train.steps={steps}"), &format!("train.eval_every={every}"), &format!("train.final_window={window}")],
        )
        .expect("config");
        (cfg.final_evaluations(), cfg.warnings())
    };
    // The paper: 2M steps, every 10k, the last 50k: five.
    assert_eq!(count(2_000_000, 10_000, 50_000), (5, vec![]));
    // The visual protocol of FQL's main.py (every 100k, a 50k window): the last evaluation alone.
    let (n, w) = count(1_000_000, 100_000, 50_000);
    assert_eq!(n, 1);
    assert!(w.len() == 1 && w[0].contains("train.final_window = 50000") && w[0].contains("train.eval_every = 100000"), "{w:?}");
    assert!(w[0].contains("averages 1 evaluation only"), "{w:?}");
    // An off-grid last step is evaluated too; a window wider than the run counts every evaluation.
    assert_eq!(count(2500, 1000, 1000).0, 1 + 1);
    assert_eq!(count(3000, 1000, 100_000).0, 3);
    // No window, or no evaluation interval: the end only.
    assert_eq!(count(3000, 1000, 0).0, 0);
    assert_eq!(count(3000, 0, 3000).0, 1);
    // The CPU study's sweep settings: 15k steps, every 1.5k, the last 4.5k: three.
    assert_eq!(count(15_000, 1500, 4500), (3, vec![]));
    // No evaluation at all: nothing to warn about.
    let cfg = with(Algo::Bc, "hopper-medium-v2", &["train.eval_episodes=0"]).expect("config");
    assert_eq!((cfg.final_evaluations(), cfg.warnings().len()), (0, 0));
}

#[test]
fn the_visual_presets_follow_the_papers_protocol() {
    for task in [
        "visual-cube-single-singletask-task1-v0",
        "visual-cube-double-singletask-task1-v0",
        "visual-puzzle-3x3-singletask-task1-v0",
        "visual-puzzle-4x4-singletask-task1-v0",
    ] {
        let cfg = with(Algo::Nsac, task, &[]).expect(task);
        assert_eq!((cfg.train.eval_every, cfg.train.eval_episodes, cfg.train.final_window), (10_000, 10, 50_000), "{task}");
        assert_eq!(cfg.final_evaluations(), 5, "{task}");
        assert!(cfg.warnings().is_empty(), "{task}: {:?}", cfg.warnings());
    }
}

#[test]
fn every_task_of_an_ogbench_family_reads_the_familys_preset() {
    use nspg_agents::config::preset_for;
    let name = |task: &str| preset_for(Algo::Nsac, task).map(|(n, _)| n);
    assert_eq!(name("visual-cube-single-singletask-task3-v0").as_deref(), Some("visual-cube-single-singletask-task1-v0"));
    assert_eq!(name("cube-single-singletask-v0").as_deref(), Some("cube-single-singletask"));
    assert_eq!(name("puzzle-3x3-singletask-task4-v0").as_deref(), Some("puzzle-3x3-singletask"));
    assert_eq!(name("antmaze-large-singletask-task2-v0").as_deref(), Some("antmaze-large-singletask"));
    assert_eq!(name("hopper-medium-v2").as_deref(), Some("hopper-medium-v2"));
    assert_eq!(name("cube-single-v0"), None, "goal-conditioned ids have no preset");
    assert_eq!(name("cube-single-singletask-bogus-v0"), None);
    assert_eq!(preset_for(Algo::Dac, "cube-single-singletask-task1-v0").map(|(n, _)| n).as_deref(), Some("cube-single-singletask"));
    assert_eq!(preset_for(Algo::Dac, "visual-cube-single-singletask-task1-v0"), None, "no DAC row for pixels");
    let dac = with(Algo::Dac, "antmaze-large-singletask-task1-v0", &[]).expect("dac antmaze");
    assert_eq!((dac.agent.eta, dac.agent.dac.eta_lr, dac.agent.rho, dac.agent.critic_lr), (0.1, 0.0, 1.1, 1e-3));
    // The state rows carry the visual rows' lambda, eta, rho over, without the pixel settings.
    for (state, visual) in [
        ("cube-single-singletask-task2-v0", "visual-cube-single-singletask-task2-v0"),
        ("cube-double-singletask-task2-v0", "visual-cube-double-singletask-task2-v0"),
        ("puzzle-3x3-singletask-task4-v0", "visual-puzzle-3x3-singletask-task4-v0"),
        ("puzzle-4x4-singletask-task4-v0", "visual-puzzle-4x4-singletask-task4-v0"),
    ] {
        let (s, v) = (with(Algo::Nsac, state, &[]).expect(state), with(Algo::Nsac, visual, &[]).expect(visual));
        assert_eq!((s.agent.lambda, s.agent.eta, s.agent.rho), (v.agent.lambda, v.agent.eta, v.agent.rho), "{state}");
        assert_eq!(s.agent.encoder, nspg_agents::nn::encoder::EncoderKind::None, "{state}");
        assert_eq!((s.train.frame_stack, s.train.reward_tune), (1, nspg_agents::data::RewardTune::None), "{state}");
        assert!(s.warnings().is_empty(), "{state}");
    }
    // OGBench AntMaze carries D4RL's -play rows, without D4RL's reward rescaling.
    let og = with(Algo::Nsac, "antmaze-medium-singletask-task1-v0", &[]).expect("og antmaze");
    let d4rl = with(Algo::Nsac, "antmaze-medium-play-v0", &[]).expect("d4rl antmaze");
    assert_eq!((og.agent.lambda, og.agent.eta, og.agent.rho), (d4rl.agent.lambda, d4rl.agent.eta, d4rl.agent.rho));
    assert_eq!(og.agent.target_reduction, d4rl.agent.target_reduction);
    assert_eq!(og.train.reward_tune, nspg_agents::data::RewardTune::None);
    // OGBench's combined dataset names resolve to the env and its family's preset.
    let named = with(Algo::Nsac, "cube-single-play-singletask-task2-v0", &[]).expect("combined");
    assert_eq!((named.train.task.as_str(), named.agent.lambda), ("cube-single-singletask-task2-v0", 0.3));
}

#[test]
fn dac_reads_its_runs_sh_rows_on_d4rl_antmaze() {
    // DAC's runs.sh: eta fixed at 0.1, maxQ, rho and the critic's learning rate per maze.
    for (task, rho, critic_lr) in [
        ("antmaze-medium-play-v0", 1.0, 3e-4),
        ("antmaze-medium-diverse-v0", 1.0, 3e-4),
        ("antmaze-large-play-v0", 1.1, 1e-3),
        ("antmaze-large-diverse-v0", 1.0, 1e-3),
    ] {
        assert_eq!(nspg_agents::config::preset_for(Algo::Dac, task).map(|(n, _)| n).as_deref(), Some(task));
        let dac = with(Algo::Dac, task, &[]).expect(task);
        assert_eq!((dac.agent.eta, dac.agent.dac.eta_lr, dac.agent.rho, dac.agent.critic_lr), (0.1, 0.0, rho, critic_lr), "{task}");
        assert_eq!(dac.agent.target_reduction, with(Algo::Nsac, task, &[]).expect(task).agent.target_reduction, "{task}");
        assert_eq!(dac.train.reward_tune, nspg_agents::data::RewardTune::IqlLocomotion, "{task}");
    }
}

#[test]
fn baselines_read_their_own_section_and_the_shared_discount_rate_and_encoder() {
    use nspg_agents::config::ignored_by;
    for algo in [Algo::Rebrac, Algo::Iql, Algo::Fql] {
        let own = format!("agent.{}.hidden_dims", algo.name());
        for key in ["agent.gamma", "agent.tau", "agent.encoder", own.as_str(), "train.steps"] {
            assert!(!ignored_by(algo, key), "{algo:?} reads {key}");
        }
        for key in ["agent.lambda", "agent.eta", "agent.hidden_dims", "agent.nsac.mc_samples", "agent.num_critics"] {
            assert!(ignored_by(algo, key), "{algo:?} never reads {key}");
        }
    }
    assert!(ignored_by(Algo::Iql, "agent.fql.alpha") && ignored_by(Algo::Fql, "agent.iql.alpha"));
    assert!(ignored_by(Algo::Nsac, "agent.fql.alpha") && ignored_by(Algo::Bc, "agent.rebrac") && !ignored_by(Algo::Nsac, "agent.lambda"));
    // FQL's README presets: every cube-single task reads alpha = 300, puzzle 1000, the visual tasks theirs.
    for (task, alpha) in [
        ("cube-single-play-singletask-task2-v0", 300.0),
        ("cube-single-singletask-task5-v0", 300.0),
        ("puzzle-3x3-play-singletask-task4-v0", 1000.0),
        ("visual-cube-double-singletask-task1-v0", 100.0),
    ] {
        let cfg = with(Algo::Fql, task, &[]).expect("preset");
        assert_eq!(cfg.agent.fql.alpha, alpha, "{task}");
    }
    let cfg = with(Algo::Rebrac, "visual-cube-single-singletask-task1-v0", &[]).expect("preset");
    assert_eq!((cfg.agent.rebrac.alpha_actor, cfg.train.frame_stack, cfg.train.steps), (1.0, 3, 500_000));
    // Without a preset a baseline keeps the reference's defaults; α = 0 is valid.
    let cfg = with(Algo::Iql, "hopper-medium-v2", &["agent.iql.alpha=0"]).expect("alpha 0");
    assert_eq!((cfg.agent.iql.alpha, cfg.agent.iql.expectile, cfg.agent.iql.hidden_dims.len()), (0.0, 0.9, 4));
}

#[test]
fn rescaled_rewards_on_an_ogbench_singletask_task_are_a_warning() {
    // No preset (IQL and ReBRAC have none for the puzzles): the default rule
    // rescales the rewards, which changes IQL's effective inverse temperature; the warning names
    // the field.
    for (algo, task) in [(Algo::Iql, "puzzle-3x3-singletask-task4-v0"), (Algo::Rebrac, "puzzle-4x4-singletask-task2-v0")] {
        let w = with(algo, task, &[]).expect(task).warnings();
        let want = format!("train.reward_tune = \"iql_locomotion\" on {task}");
        assert!(w.iter().any(|l| l.contains(&want) && l.contains("\"none\"")), "{w:?}");
    }
    // Said as meant, a preset that says none, BC (which reads no reward), and D4RL tasks: silent.
    for (algo, task, set) in [
        (Algo::Rebrac, "puzzle-3x3-singletask-task4-v0", &["train.reward_tune=\"none\""][..]),
        (Algo::Rebrac, "cube-single-singletask-task2-v0", &[][..]),
        (Algo::Fql, "cube-single-singletask-task2-v0", &[][..]),
        (Algo::Iql, "cube-single-singletask-task5-v0", &[][..]),
        (Algo::Bc, "puzzle-3x3-singletask-task4-v0", &[][..]),
        (Algo::Rebrac, "hopper-medium-v2", &[][..]),
    ] {
        let w = with(algo, task, set).expect(task).warnings();
        assert!(!w.iter().any(|l| l.contains("reward_tune")), "{algo:?} {task}: {w:?}");
    }
}

#[test]
fn iql_reads_its_cpu_swept_cube_preset() {
    let cfg = with(Algo::Iql, "cube-single-singletask-task3-v0", &[]).expect("iql cube");
    assert_eq!((cfg.agent.iql.alpha, cfg.agent.iql.expectile), (0.3, 0.9));
    assert_eq!((cfg.train.reward_tune, cfg.train.steps), (nspg_agents::data::RewardTune::None, 1_000_000));
    assert!(cfg.warnings().is_empty(), "{:?}", cfg.warnings());
}

#[test]
fn rebrac_reads_its_cube_preset_on_every_cube_task() {
    for task in ["cube-single-singletask-v0", "cube-single-singletask-task2-v0", "cube-single-play-singletask-task5-v0"] {
        let cfg = with(Algo::Rebrac, task, &[]).expect(task);
        assert_eq!((cfg.agent.rebrac.alpha_actor, cfg.agent.rebrac.alpha_critic), (1.0, 0.0), "{task}");
        assert_eq!((cfg.train.reward_tune, cfg.train.steps), (nspg_agents::data::RewardTune::None, 1_000_000), "{task}");
        assert!(cfg.warnings().is_empty(), "{task}: {:?}", cfg.warnings());
    }
}
