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
