"""Paper constants, in one place, each with the section of the paper it comes from.

Paper: AlZayer, Lin, Bala, "AutoPhoto: Aesthetic Photo Capture using Reinforcement
Learning", IROS 2021 (../shared/paper/autophoto-paper.tex); details the paper leaves
open follow the authors' code as summarised in ../shared/REFERENCE.md.
"""

from __future__ import annotations

# --- Camera (Sec. 3 "Problem Setup", Sec. 6 "Implementation") -------------------------
CAMERA_HEIGHT_M = 1.5  # camera mounted 1.5 m above the floor, level (no pitch/roll)
CAMERA_HFOV_DEG = 90.0  # horizontal field of view
PAPER_IMAGE_SIZE = 224  # RGB observations were 224x224 in the paper's runs

# --- Actions (Sec. 4 "RL for Aesthetic Image Capture"; indices from the authors' code) --
FORWARD_STEP_M = 0.25  # forward / backward translation
ACTION_NAMES = (
    "forward",  # 0: +0.25 m
    "left30",  # 1
    "right30",  # 2
    "capture",  # 3
    "backward",  # 4: -0.25 m
    "left10",  # 5
    "right10",  # 6
    "left90",  # 7
    "right90",  # 8
)
CAPTURE_ACTION = 3
# Yaw change per action in degrees (left = counter-clockwise = positive yaw).
ACTION_YAW_DEG = (0, 30, -30, 0, 0, 10, -10, 90, -90)
ACTION_TRANSLATION_M = (FORWARD_STEP_M, 0, 0, 0, -FORWARD_STEP_M, 0, 0, 0, 0)
N_ACTIONS = 9
N_ACTIONS_REDUCED = 5  # "w/o 10/90 rotation" ablation keeps indices 0-4 (Sec. 7.5, Table III)

# --- Our world (not in the paper: the lattice makes views cacheable by pose) ------------
MAX_SEED = 2**31 - 1  # every seed (a scene's, a start state's, a training run's) is an integer in [0, MAX_SEED]
YAW_LATTICE_DEG = 10  # every action turns by a multiple of 10 degrees
POSITION_LATTICE_M = 0.05  # positions snap to a 5 cm grid (also the occupancy cell)
AGENT_RADIUS_M = 0.2  # collision radius of the camera platform
#: the demo's capture (``make demo``, the defaults of ``autophoto capture`` and ``capture()``): a loft
#: of the unseen family, from the start of the shipped Table II that shows the agent's usual
#: episode there (autophoto.evaluation.capture.representative_start; a test checks it)
DEMO_FAMILY, DEMO_SEED, DEMO_START = "lofts", 2001, 63

# --- Aesthetic model (Sec. 5, 6.1) ------------------------------------------------------
AES_RANK_MARGIN = 1.0  # Sec. 5 eq. 1: l_rank = max(0, phi(s2) - phi(s1) + 1)
AES_LAMBDA = 0.6  # Sec. 5 eq. 3: weight of l_rank; (1 - lambda) weighs l_robust
AES_LAMBDA_SIM = 0.875  # Sec. 5 eq. 2: weight of l_sim inside l_robust
AES_LAMBDA_EXPO = 0.125  # Sec. 5 eq. 2: weight of l_expo inside l_robust
MIN_CROP_PX = (1, 5)  # Sec. 6.1: minimal crop removes 1-5 px from each side (inclusive)
EXPOSURE_OVER = 4.0  # Sec. 6.1: over-exposure multiplies brightness by 4
EXPOSURE_UNDER = 0.5  # Sec. 6.1: under-exposure multiplies brightness by 0.5
AES_TRAIN_ITERS = 210_000  # Sec. 6.1: iterations of aesthetic-model training
AES_BATCH_SIZE = 32  # Sec. 6.1: batch size of aesthetic-model training
AES_FEATURE_DIM = 960  # Sec. 6.2: pooled outputs of the 4 ResNet18 stages, 64+128+256+512
IMAGENET_MEAN = (0.485, 0.456, 0.406)  # input normalisation (authors' code, REFERENCE.md)
IMAGENET_STD = (0.229, 0.224, 0.225)

# --- Environment: reward and threshold (Sec. 4, 6.2; REFERENCE.md "Reward") ------------
EXPLORATION_SCALE = 0.1  # Sec. 4: exploration bonus 0.1 * Gamma(zeta)
EXPLORATION_DECAY = 0.9999  # Sec. 4: Gamma(zeta) = 0.9999 ** zeta, zeta = movement steps since training began
TIME_PENALTY = 0.005  # Sec. 4: beta, the k-th move of an episode is penalised beta * (k - 1)
CAPTURE_SUCCESS_REWARD = 1.0  # Sec. 4: CAPTURE with phi(s_T) > tau
CAPTURE_FAILURE_REWARD = -1.0  # Sec. 4: CAPTURE with phi(s_T) <= tau
TRUNCATION_REWARD = -1.0  # authors' code: running past the action cap in training ends with -1
MAX_EPISODE_ACTIONS = 100  # authors' code: cap of 100 actions (evaluation forces CAPTURE at the 100th)
VIEW_BANK_SIZE = 2000  # Sec. 6.2: N = 2000 random views per scene
TAU_K = 100  # Sec. 6.2: tau = mean + std of the K = 100 nearest sampled views (by position)
TAU_RADIUS_M = 2.0  # authors' code variant: all samples within 2 m
SCENE_SWITCH_EPISODES = 250  # authors' code: each environment switches scene every 250 episodes
RESAMPLE_TRIES = 10  # Sec. 6.2: training starts below (scene mean - std) are re-drawn (up to 10 tries here)

# --- Agents, baselines and evaluation (Sec. 4, 6.2, 7; REFERENCE.md "Policy", "Evaluation") ---
BASELINE_BUDGET_STEPS = 16  # Sec. 7.2: baselines get 16 steps, the learned agent's median episode length
EVAL_EPISODES_PER_SCENE = 100  # Sec. 6.2: 100 episodes per unseen scene
PPO_N_ENVS = 8  # Sec. 6.2: a batch of 8 environments
PPO_TOTAL_STEPS_PAPER = 1_500_000  # Sec. 6.2: 1.5 M training steps
PPO_MILESTONES = (50_000, 100_000, 200_000, 500_000, 1_000_000, 1_500_000)  # authors' checkpoints
PPO_GAMMA = 0.99  # REFERENCE.md: library defaults of the time (TF stable-baselines PPO2)
PPO_N_STEPS = 128
PPO_LEARNING_RATE = 2.5e-4
PPO_ENT_COEF = 0.01
PPO_GAE_LAMBDA = 0.95
PPO_N_EPOCHS = 4
PPO_CLIP_RANGE = 0.2
PPO_VF_COEF = 0.5
PPO_MAX_GRAD_NORM = 0.5
PPO_N_MINIBATCHES = 8  # authors: minibatches = number of environments
POLICY_PRE_LSTM = 512  # authors' net: features -> FC 512 -> LSTM 256 -> FC 256 -> FC 256 -> heads FC 128
POLICY_LSTM = 256
POLICY_TRUNK = (256, 256)
POLICY_HEAD = 128
IMITATION_DEMOS_PAPER = 17_000  # Sec. 6.2: 17K demonstrations from the training scenes
IMITATION_LR = 1e-4  # Sec. 6.2: Adam 1e-4
IMITATION_LR_DECAY = 0.95  # Sec. 6.2: exponential decay 0.95 (per epoch)
IMITATION_EPOCHS = 50  # Sec. 6.2: 50 epochs
STUDY_SENTINELS = 3  # Sec. 7: three sentinel pairs of identical views per participant
