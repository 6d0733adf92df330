"""`make mutants`: single mutations of the core logic, each of which the tests must catch.

Each mutant replaces one exact piece of text (found exactly once) in one file of a temporary
copy of the checkout (the files git tracks plus the untracked ones it does not ignore), then
runs the tests that should catch it (``AUTOPHOTO_QUICK=1 pytest -x -q``) with the copy first on
PYTHONPATH, after checking that the copy's ``autophoto`` is the one imported. A mutant whose
tests still pass is MISSED. First the union of the listed tests runs on the unmutated copy (a
failing baseline would make every mutant look caught).

    python tools/mutants.py            # every mutant; exit 1 if one is missed
    python tools/mutants.py --list     # the mutants, one a line
    python tools/mutants.py --only NAME [--only NAME ...] [--no-baseline]

No bytecode is written in the copy (PYTHONDONTWRITEBYTECODE), so a mutation of the same size
written in the same second never runs a stale .pyc.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NET = "tests/agents/test_mutation_net.py::"
ENV_PHOTO = "tests/env/test_env_photo.py::"
REWARDS = "tests/env/test_env_threshold_rewards.py::"
LOSSES = "tests/aesthetics/test_aesthetics_losses.py::"
NAV = "tests/world/test_world_navigation.py::"
PPO_T = "tests/agents/test_agents_ppo.py::"
TERMS_T = "tests/aesthetics/test_rater_terms.py::"
FAST_T = "tests/runtime/test_fast_tier.py::"
PHOTO_T = "tests/runtime/test_photographers.py::"
REACH_T = "tests/test_config_reach.py::"


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str
    old: str
    new: str
    tests: tuple[str, ...]
    what: str


M = Mutant
MUTANTS: tuple[Mutant, ...] = (
    # --- the eleven the suite missed before issue 12 ------------------------------------------
    M("tau-k-20", "autophoto/constants.py", "TAU_K = 100", "TAU_K = 20",
      (NET + "test_paper_setup_constants",), "K = 20 nearest views for tau instead of the paper's 100"),
    M("env-tau-k-default", "autophoto/env/config.py", "tau_k: int = TAU_K", "tau_k: int = 20",
      (NET + "test_default_bank_of_2000_and_tau_of_the_100_nearest_reach_the_env",),
      "the env's default K is not the paper's"),
    M("bank-size-200", "autophoto/constants.py", "VIEW_BANK_SIZE = 2000", "VIEW_BANK_SIZE = 200",
      (NET + "test_paper_setup_constants",), "N = 200 bank views instead of 2000"),
    M("env-bank-size-default", "autophoto/env/config.py", "bank_size: int = VIEW_BANK_SIZE", "bank_size: int = 200",
      (NET + "test_default_bank_of_2000_and_tau_of_the_100_nearest_reach_the_env",),
      "the env's default bank size is not N = 2000"),
    M("agent-bank-size-default", "autophoto/env/config.py", "bank_size: int = VIEW_BANK_SIZE", "bank_size: int = 200",
      (NET + "test_paper_setup_constants",), "AgentConfig's default bank size (its env's) is not N = 2000"),
    M("action-cap-50", "autophoto/constants.py", "MAX_EPISODE_ACTIONS = 100", "MAX_EPISODE_ACTIONS = 50",
      (NET + "test_paper_setup_constants",), "a 50-action cap instead of 100"),
    M("env-action-cap-default", "autophoto/env/config.py", "max_actions: int = MAX_EPISODE_ACTIONS",
      "max_actions: int = 50", (NET + "test_default_cap_of_100_actions",), "the env's default cap is not 100"),
    M("scene-switch-100", "autophoto/constants.py", "SCENE_SWITCH_EPISODES = 250", "SCENE_SWITCH_EPISODES = 100",
      (NET + "test_paper_setup_constants",), "scenes switch every 100 episodes instead of 250"),
    M("env-scene-switch-default", "autophoto/env/config.py", "scene_switch: int = SCENE_SWITCH_EPISODES",
      "scene_switch: int = 100", (NET + "test_default_scene_switch_every_250_episodes",),
      "the env's default scene switch is not 250"),
    M("capture-judges-start-view", "autophoto/env/photo_env.py", "r = self.reward_cfg.capture(self.phi, self.tau)",
      "r = self.reward_cfg.capture(self.start['score'], self.tau)",
      (NET + "test_capture_is_judged_on_the_current_view_after_moves",
       NET + "test_batched_capture_is_judged_on_the_current_view_after_moves"),
      "CAPTURE is rewarded on the start view, not the current one"),
    M("batched-move-keeps-old-view", "autophoto/env/vector.py", "results[i] = env.finish_move(new, phi, o, rgb)",
      "results[i] = env.finish_move(env.pose, env.phi, o, rgb)",
      (NET + "test_batched_capture_is_judged_on_the_current_view_after_moves",),
      "the batched env keeps the old view's pose and score after a move (CAPTURE judged on it)"),
    M("exploration-counts-episode-step", "autophoto/env/photo_env.py",
      "self.reward_cfg.move(self.phi, phi, self.zeta.value, self.t)", "self.reward_cfg.move(self.phi, phi, self.t, self.t)",
      (NET + "test_exploration_bonus_counts_the_shared_zeta_not_the_episode_step",),
      "the exploration bonus decays with the episode step, not the shared zeta"),
    M("no-training-resampling", "autophoto/env/photo_env.py",
      'for _ in range(RESAMPLE_TRIES if self.mode == "train" else 1):', "for _ in range(1):",
      (NET + "test_training_resamples_low_starts_and_evaluation_never_does",),
      "low training starts are not re-drawn"),
    M("eval-resampling", "autophoto/env/photo_env.py",
      'for _ in range(RESAMPLE_TRIES if self.mode == "train" else 1):\n'
      "            pose = self.nav.sample_pose(self.np_random)\n"
      "            phi, obs, rgb = self._observe(pose)\n"
      '            if self.mode != "train" or phi >= low:',
      "for _ in range(RESAMPLE_TRIES):\n"
      "            pose = self.nav.sample_pose(self.np_random)\n"
      "            phi, obs, rgb = self._observe(pose)\n"
      "            if phi >= low:",
      (NET + "test_training_resamples_low_starts_and_evaluation_never_does",),
      "evaluation re-draws low starts too"),
    M("resample-tries-1", "autophoto/constants.py", "RESAMPLE_TRIES = 10", "RESAMPLE_TRIES = 1",
      (NET + "test_paper_setup_constants", NET + "test_training_resamples_low_starts_and_evaluation_never_does"),
      "one try: low training starts are kept"),
    M("robust-loss-wrong-image", "autophoto/aesthetics/losses.py", "rb.which == 0, device=phi1.device",
      "rb.which == 1, device=phi1.device",
      (NET + "test_robustness_losses_score_s_against_its_own_crop_and_exposure",),
      "phi(s) of the robustness losses is the other image's score"),
    M("ppo-gamma-ignored", "autophoto/agents/ppo.py", "gamma=cfg.gamma,", "gamma=0.99,",
      (NET + "test_ppo_hyperparameters_and_activations_reach_the_built_model",), "cfg.gamma never reaches PPO"),
    M("ppo-ent-coef-ignored", "autophoto/agents/ppo.py", "ent_coef=cfg.ent_coef,", "ent_coef=0.0,",
      (NET + "test_ppo_hyperparameters_and_activations_reach_the_built_model",), "the entropy bonus never reaches PPO"),
    M("policy-relu", "autophoto/agents/network.py", "activation_fn=nn.Tanh)", "activation_fn=nn.ReLU)",
      (NET + "test_ppo_hyperparameters_and_activations_reach_the_built_model",), "ReLU trunk instead of tanh"),
    M("pre-lstm-relu", "autophoto/agents/network.py", "features_dim), nn.Tanh())", "features_dim), nn.ReLU())",
      (NET + "test_ppo_hyperparameters_and_activations_reach_the_built_model",), "ReLU after the FC 512"),
    # --- the kinds the suite already caught ---------------------------------------------------
    M("score-diff-sign", "autophoto/env/rewards.py", "float(phi_next - phi_prev)", "float(phi_prev - phi_next)",
      (REWARDS + "test_reward_terms_and_switches",), "the score difference has the wrong sign"),
    M("exploration-decay", "autophoto/constants.py", "EXPLORATION_DECAY = 0.9999", "EXPLORATION_DECAY = 0.999",
      (REWARDS + "test_reward_terms_and_switches",), "Gamma(zeta) = 0.999 ** zeta"),
    M("time-penalty", "autophoto/constants.py", "TIME_PENALTY = 0.005", "TIME_PENALTY = 0.05",
      (REWARDS + "test_reward_terms_and_switches",), "beta = 0.05"),
    M("capture-failure-zero", "autophoto/constants.py", "CAPTURE_FAILURE_REWARD = -1.0", "CAPTURE_FAILURE_REWARD = 0.0",
      (REWARDS + "test_reward_terms_and_switches",), "a failed CAPTURE costs nothing"),
    M("capture-tie-wins", "autophoto/env/rewards.py", "self.success if phi > tau", "self.success if phi >= tau",
      (REWARDS + "test_reward_terms_and_switches",), "phi == tau counts as a success"),
    M("tau-sample-std", "autophoto/env/threshold.py", "return float(s.mean() + s.std())",
      "return float(s.mean() + s.std(ddof=1))", (REWARDS + "test_knn_threshold_is_mean_plus_population_std",),
      "tau uses the sample std"),
    M("tau-mean-only", "autophoto/env/threshold.py", "return float(s.mean() + s.std())", "return float(s.mean())",
      (REWARDS + "test_knn_threshold_is_mean_plus_population_std",), "tau = mean, without the std"),
    M("collisions-not-counted", "autophoto/env/photo_env.py", "self.collisions += int(hit)\n        return",
      "self.collisions += 0\n        return", (ENV_PHOTO + "test_collisions_leave_the_agent_in_place",),
      "collisions are not counted"),
    M("collision-moves-anyway", "autophoto/world/navigation.py",
      "                return pose, True\n        if not self.is_navigable(target.x, target.y):",
      "                return target, True\n        if not self.is_navigable(target.x, target.y):",
      (NAV + "test_forward_into_a_wall_collides", ENV_PHOTO + "test_collisions_leave_the_agent_in_place"),
      "a blocked move still moves"),
    M("action-table-yaw", "autophoto/constants.py", "ACTION_YAW_DEG = (0, 30, -30, 0, 0, 10, -10, 90, -90)",
      "ACTION_YAW_DEG = (0, 30, -30, 0, 0, -10, 10, 90, -90)", (NAV + "test_action_table",),
      "left10 and right10 swapped"),
    M("forward-step", "autophoto/constants.py", "FORWARD_STEP_M = 0.25", "FORWARD_STEP_M = 0.2",
      (NAV + "test_action_table",), "a 20 cm step"),
    M("rank-loss-sign", "autophoto/aesthetics/losses.py", "torch.clamp(phi_neg - phi_pos + margin, min=0)",
      "torch.clamp(phi_pos - phi_neg + margin, min=0)", (LOSSES + "test_rank_loss_by_hand",),
      "the hinge prefers the wrong image"),
    M("sim-loss-half", "autophoto/aesthetics/losses.py", "(0.5 * (phi - phi_min_crop) ** 2)",
      "((phi - phi_min_crop) ** 2)", (LOSSES + "test_sim_and_expo_loss_by_hand",), "l_sim without the 1/2"),
    M("loss-lambda", "autophoto/constants.py", "AES_LAMBDA = 0.6", "AES_LAMBDA = 0.5",
      (LOSSES + "test_paper_constants", LOSSES + "test_combined_weights"), "lambda = 0.5"),
    M("loss-weights-swapped", "autophoto/aesthetics/losses.py", "robust = self.lam_sim * sim + self.lam_expo * expo",
      "robust = self.lam_expo * sim + self.lam_sim * expo", (LOSSES + "test_combined_weights",),
      "lambda_sim and lambda_expo swapped"),
    M("success-se", "autophoto/evaluation/protocol.py", "math.sqrt(p * (1.0 - p) / n)", "math.sqrt(p * (1.0 - p) / (n - 1))",
      ("tests/evaluation/test_evaluation.py::test_summarize_maths",), "the binomial standard error divides by N - 1"),
    M("study-se", "autophoto/evaluation/study.py", "float(x.std(ddof=1) / math.sqrt(n))", "float(x.std() / math.sqrt(n))",
      ("tests/evaluation/test_evaluation.py::test_study_real_panel_smoke",), "the study's standard error uses ddof = 0"),
    M("greedy-moves-downhill", "autophoto/agents/baselines.py", "if not best_s > env.phi:", "if best_s > env.phi:",
      ("tests/agents/test_agents_baselines.py::test_greedy_climbs_to_the_argmax_of_a_bowl",),
      "Greedy stops when a neighbour is better"),
    M("lstm-state-dropped", "autophoto/agents/ppo.py", "self.model.predict(obs, state=state,",
      "self.model.predict(obs, state=None,", (PPO_T + "test_run_episode_passes_state_and_episode_start",),
      "the LSTM state is not carried between decisions"),
    M("resume-replays-episodes", "autophoto/agents/ppo.py",
      "        env.venv.seed(cfg.seed + int(state[\"num_timesteps\"]))", "        pass",
      (PPO_T + "test_train_checkpoints_and_resumes",),
      "a resumed run's environments are not re-seeded (they replay the first part's episodes)"),
    M("fine-tune-ignores-start", "autophoto/agents/ppo.py", "    elif init is not None:",
      "    elif init is not None and False:", (PPO_T + "test_a_fine_tune_starts_from_another_runs_checkpoint",),
      "--init-from builds a fresh policy instead of loading the start's weights"),
    # --- the tests issue 12 found weak ------------------------------------------------------------
    M("gallery-picks-worst", "autophoto/viz/figures.py", "key=lambda i: -_showcase_score(views[i])",
      "key=lambda i: _showcase_score(views[i])", ("tests/cli/test_cli_and_viz.py::test_gallery_pick_furnished_prefers_furniture",),
      "the furnished gallery shows the least furnished views"),
    M("study-median", "autophoto/evaluation/study.py", '"mean": float(x.mean()) if n else None',
      '"mean": float(np.median(x)) if n else None', ("tests/evaluation/test_evaluation.py::test_study_real_panel_smoke",),
      "the study reports the median judgement as its mean"),
    # --- the fast tier's hand-computed nets (rater terms, config reach, photographers, env rules) ---
    M("rater-bottom-cut-full", "autophoto/aesthetics/rater/terms.py", "BOTTOM_CUT_WEIGHT = 0.5", "BOTTOM_CUT_WEIGHT = 1.0",
      (TERMS_T + "test_truncation_counts_subjects_only_and_the_bottom_edge_half",),
      "a cut by the bottom edge weighs as much as the other edges"),
    M("rater-band-flat", "autophoto/aesthetics/rater/terms.py", "bw = (band - np.arange(band)) / band",
      "bw = np.ones(band)", (TERMS_T + "test_border_band_weights_three_lines_3_2_1_on_a_100px_frame",),
      "the border band weighs its lines equally instead of 3:2:1"),
    M("rater-main-by-share", "autophoto/aesthetics/rater/terms.py", "k = int(np.argmax(m))",
      "k = int(np.argmax(an.share))", (TERMS_T + "test_main_subject_by_hand",),
      "the main subject is the largest object, not the largest saliency mass"),
    M("rater-clip-hi-strict", "autophoto/aesthetics/rater/terms.py", "clip_hi = float((mx >= 250).mean())",
      "clip_hi = float((mx > 250).mean())", (TERMS_T + "test_exposure_clipping_and_washed_out_by_hand",),
      "a channel at exactly 250 is not counted as clipped"),
    M("tau-manhattan", "autophoto/env/threshold.py",
      "d2 = (bank.poses[:, 0] - x) ** 2 + (bank.poses[:, 1] - y) ** 2",
      "d2 = np.abs(bank.poses[:, 0] - x) + np.abs(bank.poses[:, 1] - y)",
      (FAST_T + "test_knn_tau_is_euclidean_in_x_and_y_by_hand",), "the K nearest views by city-block distance"),
    M("radius-exclusive", "autophoto/env/threshold.py", "return np.flatnonzero(d2 <= r * r)",
      "return np.flatnonzero(d2 < r * r)", (FAST_T + "test_knn_tau_is_euclidean_in_x_and_y_by_hand",),
      "a bank view exactly at the radius is left out"),
    M("eval-cap-one-late", "autophoto/env/photo_env.py",
      'return action == CAPTURE_ACTION or (self.mode == "eval" and self.t + 1 >= self.max_actions)',
      'return action == CAPTURE_ACTION or (self.mode == "eval" and self.t + 1 > self.max_actions)',
      (FAST_T + "test_evaluation_forces_capture_at_exactly_the_cap",), "evaluation forces CAPTURE one action late"),
    M("resample-equal-low", "autophoto/env/photo_env.py", 'if self.mode != "train" or phi >= low:',
      'if self.mode != "train" or phi > low:',
      (FAST_T + "test_a_start_exactly_at_scene_mean_minus_std_is_kept_and_one_below_is_redrawn",),
      "a start exactly at scene mean - std is re-drawn"),
    M("cache-key-without-features", "autophoto/env/vector.py", "key = (env.scene.hash, pose.key, env.features)",
      "key = (env.scene.hash, pose.key)", (FAST_T + "test_view_cache_key_is_scene_hash_pose_lattice_key_and_feature_mode",),
      "the view cache serves multi-layer features to a last-layer env"),
    M("eval-resume-reruns", "autophoto/evaluation/protocol.py",
      "            todo = [m for m in methods if (sname, m) not in blocks]", "            todo = list(methods)",
      (FAST_T + "test_evaluation_resume_skips_the_finished_blocks",), "a resumed evaluation runs finished blocks again"),
    M("blocked-unmasked", "autophoto/runtime/photographer.py", "        masked[sorted(self._refused)] = -torch.inf",
      "        pass", (PHOTO_T + "test_policy_photographer_acts_on_the_policy_and_blocked_takes_the_next_best",),
      "blocked() may answer the refused action again"),
    M("blocked-forgets-memory", "autophoto/runtime/photographer.py", "        obs, state, start = self._last",
      "        obs, state, start = self._last[0], self.state, self.start",
      (PHOTO_T + "test_policy_photographer_acts_on_the_policy_and_blocked_takes_the_next_best",),
      "blocked() re-decides from the memory after the frame instead of the one the frame was seen with"),
    M("study-side-fixed", "autophoto/evaluation/study.py", "                captured_left = bool(prng.random() < 0.5)",
      "                captured_left = True",
      (PHOTO_T + "test_the_study_places_the_captured_photo_on_a_random_side_and_scores_by_side",),
      "the captured photo is always shown on the left"),
    M("capture-initial-wrong-pose", "autophoto/evaluation/capture.py",
      "initial, captured = r.render_rgb(poses[0]), r.render_rgb(poses[-1])",
      "initial, captured = r.render_rgb(poses[1]), r.render_rgb(poses[-1])",
      (PHOTO_T + "test_capture_photographs_are_renders_of_the_first_and_final_poses",),
      "initial.png shows the view after the first move"),
    M("body-limit-per-chunk", "autophoto/evaluation/studyweb/app.py", "            size += len(chunk)",
      "            size = len(chunk)", (PHOTO_T + "test_body_limit_refuses_declared_and_streamed_bodies_over_the_limit",),
      "a chunked body is limited per chunk, not in total"),
    M("ppo-gae-lambda-ignored", "autophoto/agents/ppo.py", "gae_lambda=cfg.gae_lambda,", "gae_lambda=0.95,",
      (REACH_T + "test_agent_config_field_reaches_the_built_model",), "cfg.gae_lambda never reaches PPO"),
    M("agent-env-ignored", "autophoto/agents/config.py",
      "        return replace(self.env, mode=mode, bank_cache=bank_cache, progress=progress)",
      "        return EnvConfig(mode=mode, bank_cache=bank_cache, progress=progress)",
      (REACH_T + "test_agent_config_field_reaches_the_built_model", REACH_T + "test_agent_env_field_reaches_the_built_model"),
      "AgentConfig.env never reaches the envs"),
    M("env-tau-radius-ignored", "autophoto/env/photo_env.py", "self.tau_radius = float(cfg.tau_radius)",
      "self.tau_radius = 2.0", (REACH_T + "test_envconfig_field_reaches_the_built_env",), "tau_radius never reaches tau"),
    M("aes-weight-decay-ignored", "autophoto/aesthetics/train.py",
      "    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)",
      "    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=1e-4)",
      (REACH_T + "test_trainconfig_schedule_optimiser_seed_and_sources_reach_training",),
      "TrainConfig.weight_decay never reaches the optimiser"),
)


def find(name: str) -> Mutant:
    for m in MUTANTS:
        if m.name == name:
            return m
    raise SystemExit(f"mutants: error: no mutant {name!r}; `python tools/mutants.py --list` lists them")


def apply(m: Mutant, root: Path) -> str:
    """Apply ``m`` under ``root``; returns the original text. Raises ValueError unless the old
    text occurs exactly once (a mutant of code that moved must be updated, not skipped)."""
    path = root / m.file
    if not path.is_file():
        raise ValueError(f"mutant {m.name}: {m.file} does not exist; update tools/mutants.py")
    text = path.read_text()
    n = text.count(m.old)
    if n != 1:
        raise ValueError(f"mutant {m.name}: its old text occurs {n} times in {m.file} (must be exactly once); "
                         f"update tools/mutants.py: {m.old!r}")
    path.write_text(text.replace(m.old, m.new))
    return text


def copy_tree(dest: Path) -> None:
    """The files git tracks plus the untracked ones it does not ignore (what a clone would hold,
    with this checkout's edits)."""
    out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                         check=True, capture_output=True).stdout.decode()
    for rel in filter(None, out.split("\0")):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def _env(copy: Path) -> dict:
    env = dict(os.environ, AUTOPHOTO_QUICK="1", PYTHONDONTWRITEBYTECODE="1")
    env["PYTHONPATH"] = os.pathsep.join([str(copy), *filter(None, [os.environ.get("PYTHONPATH")])])
    return env


def check_import(copy: Path) -> None:
    got = subprocess.run([sys.executable, "-c", "import autophoto; print(autophoto.__file__)"], cwd=copy,
                         env=_env(copy), capture_output=True, text=True)
    where = Path(got.stdout.strip() or "?").resolve()
    if got.returncode or copy.resolve() not in where.parents:
        raise SystemExit(f"mutants: error: the copy's autophoto is not the one imported (got {where}; "
                         f"{got.stderr.strip()[-300:]})")


def run_tests(copy: Path, tests, timeout: float) -> tuple[int, str, float]:
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-rf", "-p", "no:cacheprovider", *tests]
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, cwd=copy, env=_env(copy), capture_output=True, text=True, timeout=timeout)
        rc, out = p.returncode, p.stdout + p.stderr
    except subprocess.TimeoutExpired:
        rc, out = -1, f"timed out after {timeout:.0f} s"
    return rc, out, time.perf_counter() - t0


def _failed(out: str) -> str:
    names = re.findall(r"^FAILED (\S+)", out, flags=re.M)
    return ", ".join(n.split("::", 1)[-1] for n in names) or "?"


def run(mutants, baseline: bool = True, timeout: float = 900.0) -> int:
    with tempfile.TemporaryDirectory(prefix="autophoto-mutants-") as tmp:
        copy = Path(tmp) / "repo"
        copy.mkdir()
        copy_tree(copy)
        check_import(copy)
        for m in mutants:  # every old text must be there before anything runs
            (copy / m.file).write_text(apply(m, copy))
        if baseline:
            union = list(dict.fromkeys(t for m in mutants for t in m.tests))
            rc, out, secs = run_tests(copy, union, timeout * 2)
            print(f"baseline ({len(union)} tests, unmutated): {'pass' if rc == 0 else 'FAIL'} in {secs:.0f} s",
                  flush=True)
            if rc != 0:
                print(out[-3000:])
                return 2
        rows = []
        for m in mutants:
            original = apply(m, copy)
            try:
                rc, out, secs = run_tests(copy, m.tests, timeout)
            finally:
                (copy / m.file).write_text(original)
            status = "caught" if rc == 1 else "MISSED" if rc == 0 else f"ERROR (rc {rc})"
            by = _failed(out) if rc == 1 else "-" if rc == 0 else (out.strip().splitlines() or ["?"])[-1]
            rows.append((m.name, status, by, secs))
            print(f"{m.name:36s} {status:8s} {secs:6.1f} s  {by}", flush=True)
    missed = [r for r in rows if r[1] != "caught"]
    print(f"\n{len(rows) - len(missed)} of {len(rows)} mutants caught" + (
        f"; not caught: {', '.join(r[0] for r in missed)}" if missed else ""))
    return 1 if missed else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="mutants", description=__doc__.split("\n\n")[0])
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--only", action="append", metavar="NAME", help="run only this mutant (repeatable)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run of the tests")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per mutant's tests (default 900)")
    args = ap.parse_args(argv)
    chosen = [find(n) for n in args.only] if args.only else list(MUTANTS)
    if args.list:
        for m in chosen:
            print(f"{m.name:36s} {m.file:34s} {m.what}")
        return 0
    return run(chosen, baseline=not args.no_baseline, timeout=args.timeout)


if __name__ == "__main__":
    sys.exit(main())
