"""The paper's heuristic baselines (Sec. 6.2, Table II): Random, Rule of Thirds, Greedy, Key Frame.

Paper, Sec. 6.2 ("we limit the total number of steps to 16 steps ... to match the median number
of steps taken by our method"):

* **Random** uniformly samples actions.
* **Rule of Thirds** aligns an object of interest on the lower-left or lower-right third of the
  image. At each step the salient objects are computed with the saliency network BASNet; if one
  satisfies the rule of thirds, CAPTURE; otherwise a small turn, or a move, brings it towards
  the lower-left or lower-right third; with nothing salient in view, a large turn.
* **Greedy** executes every movement action, undoes it, and takes the one that improves the
  aesthetic score the most; CAPTURE when every move would lower the score. It reaches a local
  maximum given enough steps, but each effective step costs many actions.
* **Key Frame Selection** explores the scene and backtracks to the most aesthetic view seen.

Every method here implements ``run_episode(env, budget, rng) -> info`` (see
:mod:`autophoto.agents.common`): it moves only with :func:`common.move`, looks ahead only with
:func:`common.probe`, never exceeds the :class:`common.Budget`, and ends with exactly one
CAPTURE (:func:`common.capture`).

Our deviations and choices (the paper leaves them open or we cannot follow it):

* No BASNet (no weights offline): the Rule of Thirds' default saliency is the weight-free
  *spectral residual* of Hou & Zhang (CVPR 2007), written here with numpy's FFT. The variant
  ``rule-of-thirds-oracle`` takes the renderer's segmentation instead (pixels of subject
  categories, i.e. furniture and decor, weighted by the rater's category interest): an upper
  bound on what a perfect saliency detector could give this heuristic.
* The dominant salient blob is the 8-connected component of the thresholded saliency map with
  the largest saliency mass; its (unweighted) centroid is what the rule aligns. The spectral
  residual is relative (threshold 3 x its mean), so it finds a blob in nearly every textured
  view; the large exploring turn fires on featureless views (a bare wall) and, with the oracle,
  when no furniture or decor is in view. ``saliency_hits`` counts the views that had a blob.
* A level camera cannot pitch, so the blob's image height is changed by walking: for a point
  below the camera (below the horizon, image row > H/2) the row is ``H/2 + f * dh / depth``
  with ``dh`` its height below the camera, so walking *forward* (smaller depth) moves it *down*
  in the image and walking *backward* moves it up towards the horizon. A point above the
  camera stays above the horizon (row < H/2) and can never reach the lower third; we walk
  backward then (it moves towards the horizon and a wider view may bring a lower subject in).
  Horizontal alignment comes first (10 degree turns; a turn to the left moves the scene to the
  right in the image), then vertical.
* Greedy probes all movement actions from the current pose before every move. Under the budget
  rule ``'actions'`` a probe costs 2 (the move and its undo), so a full round of 8 probes plus
  the move itself (17) does not fit a budget of 16: Greedy then captures at once without moving
  (expected; the paper's numbers imply that its probes were not charged, i.e. rule ``'moves'``).
  Greedy only starts a round when it can afford the round and the move after it.
* Key Frame explores with uniform random moves and returns to the best view by undoing the
  moves taken after it, in reverse (forward <-> backward, left k <-> right k; a move that
  collided changed nothing and needs no undo). It explores only while the budget left still
  pays for the way back plus the next move and its own undo, so the total stays within the
  limit. Our navigator snaps positions to a 5 cm lattice with round-half-to-even, so at some
  headings (30, 60, 120, ... degrees) a forward move followed by a backward move can end one
  cell (5 cm) away from where it started; Key Frame then keeps undoing the remaining moves (it
  ends within a few centimetres of the best view) and reports ``keyframe_returned=False``. An
  undo that collides ends the return: it captures where it is.
"""

from __future__ import annotations

import math

import numpy as np

from ..constants import ACTION_TRANSLATION_M, ACTION_YAW_DEG, CAPTURE_ACTION, N_ACTIONS
from ..errors import InputError, InputTypeError
from . import common
from .common import Budget

# --- Rule of thirds ----------------------------------------------------------------------
THIRDS_TOLERANCE = 1.0 / 12.0  # centroid within this share of the width (height) of a lower
# third intersection counts as "on the third": a 10 degree turn moves the image by ~0.1 W near
# the third lines (90 degree HFOV), less than the 2/12 W wide window, so turns cannot skip it.
THIRDS_ROW = 2.0 / 3.0  # the lower third line (image rows grow downward)
THIRDS_COLUMNS = (1.0 / 3.0, 2.0 / 3.0)  # the left and right third lines
SR_SIZE = 64  # spectral residual works on a 64x64 grey image (Hou & Zhang 2007)
SR_AVG = 3  # side of the (circular) box filter that averages the log spectrum
SR_LOG_EPS = 0.1  # floor added to the amplitude before the log (grey in [0, 1], 64x64 sums): exact
# spectral nulls (synthetic or flat-shaded renders) would otherwise give log ~ -20 and dominate the residual
SR_BLUR_SIGMA = 2.5  # Gaussian smoothing of the saliency map, in pixels of the 64x64 map
SR_THRESHOLD = 3.0  # salient pixels: saliency >= 3 x the map's mean (Hou & Zhang's object maps)
FLAT_STD = 2.0 / 255.0  # a grey image with less contrast than this has nothing salient (a bare wall)
MIN_BLOB_SHARE = 0.005  # a blob smaller than 0.5 % of the frame is noise, not an object
ORACLE_MIN_INTEREST = 0.3  # oracle: subject pixels whose category interest is at least this (no rugs)
SALIENCY_MODES = ("spectral", "oracle")


# --- helpers ------------------------------------------------------------------------------
def movement_actions(n_actions: int) -> list[int]:
    """Every action of an ``n_actions`` space but CAPTURE (8 of 9, or 4 of 5)."""
    return [a for a in range(int(n_actions)) if a != CAPTURE_ACTION]


def _inverse_actions() -> dict[int, int]:
    inv = {}
    for a in movement_actions(N_ACTIONS):
        for b in movement_actions(N_ACTIONS):
            if ACTION_YAW_DEG[b] == -ACTION_YAW_DEG[a] and ACTION_TRANSLATION_M[b] == -ACTION_TRANSLATION_M[a]:
                inv[a] = b
    return inv


INVERSE_ACTION = _inverse_actions()  # forward <-> backward, left k <-> right k
assert len(INVERSE_ACTION) == N_ACTIONS - 1, INVERSE_ACTION


def _n_actions(env) -> int:
    return int(env.action_space.n)


def _check_budget(env, budget: Budget) -> None:
    if not isinstance(budget, Budget):
        raise InputTypeError(f"budget must be a common.Budget, got {type(budget).__name__}")
    cap = getattr(env, "max_actions", None)
    if cap is not None and budget.limit >= cap:
        raise InputError(f"budget limit {budget.limit} must stay below the env's cap of {cap} actions "
                         "(the env would force CAPTURE first)")


def _move(env, action: int, budget: Budget) -> bool:
    """Take one charged move; True when it collided (a move that collided leaves the pose as it
    was; a turn always changes it, a 0.25 m step always changes the 5 cm lattice position)."""
    before = env.pose
    common.move(env, action, budget)
    return ACTION_TRANSLATION_M[action] != 0 and env.pose == before


# --- Random -------------------------------------------------------------------------------
class RandomAgent:
    """Uniform random movement actions until the budget is spent, then CAPTURE."""

    name = "random"

    def run_episode(self, env, budget: Budget, rng: np.random.Generator) -> dict:
        _check_budget(env, budget)
        actions = movement_actions(_n_actions(env))
        collisions = 0
        while budget.can_move():
            collisions += _move(env, int(rng.choice(actions)), budget)
        info = common.capture(env, budget)
        info.update(method=self.name, method_collisions=collisions)
        return info


# --- Rule of thirds -----------------------------------------------------------------------
def spectral_residual_saliency(rgb: np.ndarray, size: int = SR_SIZE) -> np.ndarray:
    """Spectral residual saliency (Hou & Zhang 2007) of an RGB (or grey) image, in [0, 1], at the
    image's resolution: ``S = G * |IFFT(exp(R + i P))|^2`` with ``R = log|F| - h * log|F|`` (the
    log amplitude minus its local average), ``P`` the phase of the grey image's spectrum ``F``.
    A flat image (no contrast) gives zeros."""
    import cv2

    img = np.asarray(rgb)
    if img.ndim == 3:
        img = img[..., :3].mean(axis=2)
    if img.ndim != 2 or img.size == 0:
        raise InputError(f"expected an (H, W) or (H, W, 3) image, got shape {np.asarray(rgb).shape}")
    grey = img.astype(np.float32) / (255.0 if np.asarray(rgb).dtype == np.uint8 else 1.0)
    h, w = grey.shape
    if float(grey.std()) < FLAT_STD:
        return np.zeros((h, w), dtype=np.float32)
    small = cv2.resize(grey, (size, size), interpolation=cv2.INTER_AREA).astype(np.float64)
    spec = np.fft.fft2(small)
    log_amp = np.log(np.abs(spec) + SR_LOG_EPS)
    phase = np.angle(spec)
    # the spectrum is periodic: average over a circular SR_AVG x SR_AVG neighbourhood
    k = SR_AVG // 2
    avg = sum(np.roll(log_amp, (i, j), axis=(0, 1)) for i in range(-k, k + 1) for j in range(-k, k + 1))
    residual = log_amp - avg / SR_AVG**2
    sal = np.abs(np.fft.ifft2(np.exp(residual + 1j * phase))) ** 2
    sal = cv2.GaussianBlur(sal, (0, 0), SR_BLUR_SIGMA)
    sal = cv2.resize(sal, (w, h), interpolation=cv2.INTER_LINEAR)
    lo, hi = float(sal.min()), float(sal.max())
    if hi - lo <= 1e-12:
        return np.zeros((h, w), dtype=np.float32)
    return ((sal - lo) / (hi - lo)).astype(np.float32)


def oracle_saliency(category_id: np.ndarray) -> np.ndarray:
    """Saliency from the renderer's segmentation: the rater's interest of each subject category
    (furniture and decor; the building, windows and pixels hitting nothing are 0)."""
    from ..aesthetics.rater import CATEGORY_INTEREST
    from ..world.geometry import CATEGORIES, SUBJECT_CATEGORIES

    lut = np.array([0.0] + [CATEGORY_INTEREST.get(c, 0.0) if c in SUBJECT_CATEGORIES else 0.0
                            for c in CATEGORIES], dtype=np.float32)
    cat = np.clip(np.asarray(category_id, dtype=np.int64) + 1, 0, len(lut) - 1)
    return lut[cat]


def dominant_blob(saliency: np.ndarray, threshold: float | None = None,
                  min_share: float = MIN_BLOB_SHARE) -> tuple[float, float] | None:
    """Centroid ``(x, y)`` in pixels (x to the right, y down) of the 8-connected component of
    ``saliency >= threshold`` with the largest saliency mass; None when nothing salient (no
    component of at least ``min_share`` of the frame). ``threshold`` defaults to
    SR_THRESHOLD x the mean saliency."""
    import cv2

    sal = np.asarray(saliency, dtype=np.float32)
    if sal.ndim != 2 or not np.any(sal > 0):
        return None
    thr = SR_THRESHOLD * float(sal.mean()) if threshold is None else float(threshold)
    mask = (sal >= thr) & (sal > 0)
    n, labels, stats, cents = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if n <= 1:
        return None
    mass = np.bincount(labels.ravel(), weights=sal.ravel().astype(np.float64), minlength=n)
    mass[0] = -1.0
    mass[stats[:, cv2.CC_STAT_AREA] < max(1.0, min_share * sal.size)] = -1.0
    best = int(np.argmax(mass))
    if mass[best] <= 0:
        return None
    return float(cents[best, 0]), float(cents[best, 1])


def thirds_satisfied(blob, width: int, height: int, tolerance: float = THIRDS_TOLERANCE) -> bool:
    """True when the blob's centroid lies within ``tolerance`` (share of width and of height) of
    the lower-left or the lower-right third intersection."""
    if blob is None:
        return False
    u, v = blob[0] / width, blob[1] / height
    return abs(v - THIRDS_ROW) <= tolerance and min(abs(u - c) for c in THIRDS_COLUMNS) <= tolerance


def thirds_decision(blob, width: int, height: int, n_actions: int = N_ACTIONS,
                    tolerance: float = THIRDS_TOLERANCE, explore_left: bool = True, blocked=()) -> int:
    """The Rule of Thirds' next action for a dominant blob at pixel ``blob = (x, y)`` (or None).

    CAPTURE when :func:`thirds_satisfied`; else a small turn towards the nearer third column
    (left when the blob lies left of it: turning left moves the scene right in the image), else a
    step that moves the blob's row towards the lower third (forward moves a point below the horizon
    down, backward moves it up; above the horizon, backward); with no blob, or when the wanted
    step is in ``blocked`` (it collided from this pose), a large turn (``explore_left`` picks its
    side). Small/large turns are 10/90 degrees with 9 actions and 30 degrees with 5.
    """
    full = n_actions >= N_ACTIONS
    small = (5, 6) if full else (1, 2)  # (left, right)
    large = (7, 8) if full else (1, 2)
    explore = large[0] if explore_left else large[1]
    if blob is None:
        return explore
    if thirds_satisfied(blob, width, height, tolerance):
        return CAPTURE_ACTION
    u, v = blob[0] / width, blob[1] / height
    target = THIRDS_COLUMNS[0] if u <= 0.5 else THIRDS_COLUMNS[1]  # the nearer third; the centre: left
    if abs(u - target) > tolerance:
        return small[0] if u < target else small[1]
    if v > THIRDS_ROW:
        a = 4  # too low: backward moves it up towards the horizon
    elif v > 0.5:
        a = 0  # between the horizon and the third: forward moves it down
    else:
        a = 4  # at or above the horizon: the lower third is out of reach; step back for a wider view
    return explore if a in blocked else a


class RuleOfThirds:
    """Bring the dominant salient blob onto a lower third intersection, then CAPTURE.

    ``saliency``: 'spectral' (spectral residual on the RGB view, default) or 'oracle' (the
    renderer's segmentation of subjects). CAPTURE when the budget is spent.
    """

    name = "rule-of-thirds"

    def __init__(self, saliency: str = "spectral", tolerance: float = THIRDS_TOLERANCE):
        if saliency not in SALIENCY_MODES:
            raise InputError(f"unknown saliency {saliency!r}; use one of {', '.join(SALIENCY_MODES)}")
        if not 0.0 < float(tolerance) < 0.5:
            raise InputError(f"tolerance must be in (0, 0.5) of the frame, got {tolerance!r}")
        self.saliency, self.tolerance = saliency, float(tolerance)

    def saliency_map(self, env) -> np.ndarray:
        if self.saliency == "oracle":
            view = env.renderer.render(env.pose, depth=False, segmentation=True)
            return oracle_saliency(view.category_id)
        return spectral_residual_saliency(env.render())

    def find_blob(self, env):
        """``(blob, (width, height))`` of the current view."""
        sal = self.saliency_map(env)
        h, w = sal.shape
        thr = ORACLE_MIN_INTEREST if self.saliency == "oracle" else None
        return dominant_blob(sal, thr), (w, h)

    def run_episode(self, env, budget: Budget, rng: np.random.Generator) -> dict:
        _check_budget(env, budget)
        n = _n_actions(env)
        explore_left = bool(rng.integers(2))  # the side of this episode's exploring turns
        blocked: set[int] = set()
        seen = 0
        satisfied = False
        while True:
            blob, (w, h) = self.find_blob(env)
            seen += blob is not None
            satisfied = thirds_satisfied(blob, w, h, self.tolerance)
            if satisfied or not budget.can_move():
                break
            a = thirds_decision(blob, w, h, n, self.tolerance, explore_left, blocked)
            if _move(env, a, budget):
                blocked.add(a)
            else:
                blocked.clear()
        info = common.capture(env, budget)
        info.update(method=self.name, saliency=self.saliency, thirds_satisfied=satisfied, saliency_hits=seen)
        return info


class RuleOfThirdsOracle(RuleOfThirds):
    """Rule of Thirds with the renderer's segmentation as a perfect saliency detector."""

    name = "rule-of-thirds-oracle"

    def __init__(self, saliency: str = "oracle", tolerance: float = THIRDS_TOLERANCE):
        super().__init__(saliency, tolerance)


# --- Greedy -------------------------------------------------------------------------------
class Greedy:
    """Probe every movement action, take the best if it beats the current score, else CAPTURE.

    Ties go to the lowest action index; a strict improvement is required, so Greedy cannot cycle
    and stops at a local maximum of the score over one-move neighbours (unless the budget runs
    out first). A round starts only when its probes and the move after it are affordable.
    """

    name = "greedy"

    def run_episode(self, env, budget: Budget, rng: np.random.Generator) -> dict:
        _check_budget(env, budget)
        actions = movement_actions(_n_actions(env))
        k = len(actions)
        local_max = False
        while budget.can_move() and budget.can_probe(k):
            if budget.rule == "actions" and budget.spent + 2 * k + 1 > budget.limit:
                break  # the round would leave no room for its move
            best_a, best_s = None, -math.inf
            if hasattr(env, "prefetch"):
                env.prefetch(actions)  # one batched forward for the round (a batched env's cache)
            for a in actions:
                _, s, _ = common.probe(env, a, budget)
                if s > best_s:  # strict: the lowest index wins ties
                    best_a, best_s = a, float(s)
            if not best_s > env.phi:
                local_max = True
                break
            _move(env, best_a, budget)
        info = common.capture(env, budget)
        info.update(method=self.name, greedy_local_max=local_max)
        return info


# --- Key Frame Selection --------------------------------------------------------------------
class KeyFrame:
    """Explore with uniform random moves, then undo the moves since the best view and CAPTURE it."""

    name = "keyframe"

    def run_episode(self, env, budget: Budget, rng: np.random.Generator) -> dict:
        _check_budget(env, budget)
        actions = movement_actions(_n_actions(env))
        best_pose, best_score, best_index = env.pose, float(env.phi), 0
        since: list[tuple[int, object]] = []  # (action, pose before it) of the effective moves after the best
        explored = 0
        # explore while the budget pays for the way back, the next move and its own undo
        while budget.can_move() and budget.left >= len(since) + 2:
            a = int(rng.choice(actions))
            before = env.pose
            collided = _move(env, a, budget)
            explored += 1
            if float(env.phi) > best_score:
                best_pose, best_score, best_index, since = env.pose, float(env.phi), explored, []
            elif not collided:
                since.append((a, before))
        undone, drift, returned = 0, False, True
        for a, before in reversed(since):
            if not budget.can_move():  # cannot happen by the invariant above; be safe
                returned = False
                break
            here = env.pose
            if _move(env, INVERSE_ACTION[a], budget) or env.pose == here:
                returned = False  # the undo collided: capture where we are
                break
            undone += 1
            drift = drift or env.pose != before
        returned = returned and env.pose == best_pose
        info = common.capture(env, budget)
        info.update(method=self.name, keyframe_best_pose=best_pose, keyframe_best_score=best_score,
                    keyframe_best_index=best_index, keyframe_explored=explored, keyframe_undone=undone,
                    keyframe_returned=returned, keyframe_drift=drift)
        return info


# --- registry -----------------------------------------------------------------------------
BASELINES = {
    RandomAgent.name: RandomAgent,
    RuleOfThirds.name: RuleOfThirds,
    RuleOfThirdsOracle.name: RuleOfThirdsOracle,
    Greedy.name: Greedy,
    KeyFrame.name: KeyFrame,
}


def make_baseline(name: str, **kw):
    """A baseline by its registry name (``BASELINES``), with keyword arguments for its class."""
    if name not in BASELINES:
        raise InputError(f"unknown baseline {name!r}; known baselines: {', '.join(BASELINES)}")
    return BASELINES[name](**kw)


__all__ = [
    "BASELINES", "INVERSE_ACTION", "THIRDS_TOLERANCE", "Greedy", "KeyFrame", "RandomAgent", "RuleOfThirds",
    "RuleOfThirdsOracle", "dominant_blob", "make_baseline", "movement_actions", "oracle_saliency",
    "spectral_residual_saliency", "thirds_decision", "thirds_satisfied",
]
