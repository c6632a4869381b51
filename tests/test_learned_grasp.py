"""policies.learned.LearnedGraspPlanner: a TaskGrasp-v0 model as a planner of evaluate_grasp.py."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from policies.grasping import GraspPlanner, fit_to_trial
from policies.grasping.evaluation import env_options, evaluate, fit_planners, make_trials
from policies.learned import LearnedGraspPlanner, LearnedPolicy
from tactile_envs.envs.task_grasp import TaskGraspEnv
from tactile_envs.grasp_records import TASK_NAMES
from tactile_envs.objects import NOVEL_MUGS
from tactile_scripts import evaluate_grasp

REPO = Path(__file__).resolve().parent.parent
CONFIG = REPO / "scripts" / "configs" / "ppo.yml"


@pytest.fixture(scope="module")
def untrained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An untrained PPO of the TaskGrasp hyperparameters, saved with a manifest like train.py's."""
    import yaml
    from stable_baselines3 import PPO

    settings = yaml.safe_load(CONFIG.read_text())["TaskGrasp-v0"]
    env = TaskGraspEnv(**settings["env_kwargs"])
    try:
        model = PPO(
            settings["policy"], env, seed=3, policy_kwargs=settings["policy_kwargs"], device="cpu"
        )
    finally:
        env.close()
    out = tmp_path_factory.mktemp("tg")
    model.save(out / "tg.zip")
    (out / "tg.json").write_text(
        json.dumps({"algo": "ppo", "env_id": "TaskGrasp-v0", "env_kwargs": settings["env_kwargs"]})
    )
    return out / "tg.zip"


def test_plans_the_codebook_grasp_the_policy_picks_in_the_env(untrained: Path) -> None:
    planner = LearnedGraspPlanner.load(untrained)
    assert isinstance(planner, GraspPlanner)
    policy = LearnedPolicy.load(untrained)
    env = TaskGraspEnv(mugs="novel", codebook="thesis")  # the codebook of the ppo.yml entry
    try:
        # different tasks and handle directions give the policy different observations
        trials = make_trials(NOVEL_MUGS, TASK_NAMES, 2, seed=4)
        picked = set()
        for tr in trials:
            obs, _ = env.reset(seed=0, options=env_options(tr))
            idx = policy.act(obs)
            assert planner.choose_index(tr) == idx
            # the chosen grasp, fitted to the trial's mug as the env fits it (adapt_grasps)
            np.testing.assert_array_equal(
                planner.plan_trial(tr), fit_to_trial(env.codebook_records[idx], tr)
            )
            picked.add(idx)
        assert len(picked) >= 2, picked
    finally:
        env.close()
        planner.close()


def test_evaluate_grasp_scores_it_like_the_env_scores_the_index(untrained: Path) -> None:
    """The raw-action path of the evaluation and the env's codebook action give the same grasp."""
    name = f"learned:{untrained}"
    planners = fit_planners(None, None, 0, (name,))
    trials = make_trials(NOVEL_MUGS[:1], TASK_NAMES, 1, seed=2)
    res = evaluate(planners, trials, workers=1, env_kwargs={"mugs": "novel"})
    env = TaskGraspEnv(mugs="novel", codebook="thesis")  # the codebook of the ppo.yml entry
    try:
        for tr, r in zip(trials, res[name]):
            env.reset(seed=tr["seed"], options=env_options(tr))
            _, reward, _, _, info = env.step(planners[name].choose_index(tr))
            assert r["reward"] == pytest.approx(reward, abs=1e-9)
            assert r["success"] == info["is_success"]
    finally:
        env.close()


def test_bad_models_and_names_raise_clear_errors(tmp_path: Path, untrained: Path) -> None:
    shipped = REPO / "assets" / "checkpoints" / "exploration_ppo.zip"
    with pytest.raises(ValueError, match="'TactileExploration-v0', not TaskGrasp-v0"):
        LearnedGraspPlanner.load(shipped)
    with pytest.raises(ValueError, match="no saved model"):
        LearnedGraspPlanner.load(tmp_path / "none.zip")
    # a model of another codebook size cannot index this codebook
    with pytest.raises(ValueError, match="does not match the codebook"):
        LearnedGraspPlanner(
            LearnedPolicy.load(untrained), {"codebook": TaskGraspEnv().codebook_records[:5]}
        )
    with pytest.raises(SystemExit):
        evaluate_grasp.main(["--planners", f"learned:{tmp_path / 'missing.zip'}"])
    with pytest.raises(ValueError, match="learned:PATH"):
        fit_planners(None, None, 0, ("bogus",))


SHIPPED = REPO / "assets" / "checkpoints" / "taskgrasp_ppo.zip"


def test_shipped_taskgrasp_agent_beats_random_codebook_grasps_on_novel_mugs() -> None:
    """The shipped PPO agent (trained on the training mugs) vs random grasps of the right task.

    Same 18 trials (3 novel mugs x 2 tasks x 3 yaws), executed in MuJoCo on the floating wrist it
    was trained with (measured: 10 vs 1). The full 120-trial comparison, under the first
    release's settings, is in docs/results_learned.md (learned 77/120, random 19/120).
    """
    from policies.som import GraspCodebook
    from tactile_envs._paths import assets_dir

    codebook = GraspCodebook.load(assets_dir() / "grasps" / "codebook.npz")
    name = f"learned:{SHIPPED}"
    # the grasps executed as demonstrated, as in the agent's training (fitted to the mug, even
    # random grasps of the right task mostly hold on these mugs: the choice matters less)
    planners = fit_planners(None, codebook, 0, (name, "random"), adapt_grasps=False)
    trials = make_trials(NOVEL_MUGS, TASK_NAMES, 3, seed=1)
    # at the friction and mass the agent was trained with (the env's defaults then)
    kw = {
        "mugs": "novel",
        "friction_range": (1.0, 1.0),
        "mass_range": (1.0, 1.0),
        "arm": "floating",
    }
    res = evaluate(planners, trials, workers=1, env_kwargs=kw)
    learned = np.array([r["success"] for r in res[name]])
    rnd = np.array([r["success"] for r in res["random"]])
    print(f"successes on 18 novel-mug trials: learned {learned.sum()}, random {rnd.sum()}")
    assert learned.sum() >= rnd.sum() + 5, (learned, rnd)
    assert learned.sum() >= 9, learned


def test_a_loaded_planner_pickles_as_a_reload_of_its_file(untrained: Path) -> None:
    """Evaluation workers get the planners pickled: a loaded one comes back making the same
    choices; the perceived dims / handle direction of a trial reach the model's observation."""
    import pickle

    planner = LearnedGraspPlanner.load(untrained)
    copy = pickle.loads(pickle.dumps(planner))
    try:
        trials = make_trials(NOVEL_MUGS, TASK_NAMES, 2, seed=4)
        assert [copy.choose_index(t) for t in trials] == [planner.choose_index(t) for t in trials]
        obs, _ = planner.env.reset(seed=0, options=env_options(trials[0]))
        seen = []
        original = planner.policy.act
        planner.policy.act = lambda o: seen.append(o) or original(o)
        planner.choose_index({**trials[0], "handle_direction": -obs["handle_direction"]})
        np.testing.assert_allclose(seen[0]["handle_direction"], -obs["handle_direction"])
    finally:
        planner.close()
        copy.close()
