"""Sepsis simulator (Oberst & Sontag 2019, branch ``sim-v2``): 1440 states, 8 actions, 20 decisions.

Re-implemented from the published simulator (docs/environments.md); the readings chosen where
those facts leave room are in ``SEPSIS.md`` beside this module.

State index ``s = diabetic·720 + hr·240 + sysbp·80 + oxy·40 + glu·8 + abx·4 + vaso·2 + vent``
and action index ``a = 4·abx + 2·vent + vaso`` (the original simulator's).
The gymnasium env samples each random event of a step in turn
(:func:`simulate_step`); :func:`sepsis_mdp` gives the exact ``P`` by composing,
per vital, the branch probabilities of every event that touches it
(:func:`vital_kernels`), an independent implementation the tests compare.

Entering a state with ≥ 3 abnormal vitals is death, entering one with no
abnormal vital and no treatment on is discharge; both end the episode. Reading
``reward``: ``discharge`` (the default, the published simulator's: −1 on
entering death, +1 on entering discharge, a course still running at the 20th
decision 0) or ``survival`` (the paper's words, "+1 to surviving patients": a
course that does not die returns +1, discharged or not, one that dies −1;
paid as its Markov equivalent, −2 on entering death and 0 otherwise, every
return lower by the same 1, so every preference and normalised score is the
same). Reward features are those of the next state (:func:`state_features`).

Dataset ``paper``: 10,000 episodes of the ε-optimal policy (ε = 0.1) where the
optimal policy is exact finite-horizon DP on the exact model.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import gymnasium as gym
import numpy as np

from pbrl_bench import (
    EnvironmentDefaults,
    MDPEnvironment,
    TabularMDP,
    backward_induction,
    html_table,
    register_gym,
)

# State factors in index order (most significant first) and their sizes.
FACTORS = ("diabetic", "hr", "sysbp", "oxy", "glu", "abx", "vaso", "vent")
SIZES = (2, 3, 3, 2, 5, 2, 2, 2)
N_STATES = int(np.prod(SIZES))
N_ACTIONS = 8
N_VITALS = 3 * 3 * 2 * 5
FEATURE_DIM = 3 + 3 + 2 + 5 + 4
NORMAL = {"hr": 1, "sysbp": 1, "oxy": 1, "glu": 2}
HORIZON, EPSILON, N_EPISODES = 20, 0.1, 10_000
GYM_ID = "pbrl_bench/Sepsis-v0"
REWARDS = {"discharge": (-1.0, 1.0), "survival": (-2.0, 0.0)}
"""The ``reward`` reading -> the reward of entering (death, discharge); 0 otherwise."""

P_DIABETIC = 0.2
INIT_HR = INIT_SYSBP = np.array([0.25, 0.5, 0.25])
INIT_OXY = np.array([0.2, 0.8])
INIT_GLU = {0: np.array([0.05, 0.15, 0.6, 0.15, 0.05]), 1: np.array([0.01, 0.05, 0.15, 0.6, 0.19])}

LEVEL_NAMES = {
    "hr": ("low", "normal", "high"),
    "sysbp": ("low", "normal", "high"),
    "oxy": ("low", "normal"),
    "glu": ("very low", "low", "normal", "high", "very high"),
}
TREATMENT_NAMES = {"abx": "antibiotics", "vaso": "vasopressors", "vent": "ventilation"}


@dataclass(frozen=True)
class Patient:
    """One decoded state: vitals (``hr``, ``sysbp`` in 0..2, ``oxy`` in 0..1, ``glu`` in 0..4,
    normal = 1, 1, 1, 2), treatment flags and diabetes."""

    diabetic: int
    hr: int
    sysbp: int
    oxy: int
    glu: int
    abx: int
    vaso: int
    vent: int

    @staticmethod
    def decode(index: int) -> Patient:
        return Patient(*(int(v) for v in np.unravel_index(int(index), SIZES)))

    def encode(self) -> int:
        return int(np.ravel_multi_index(tuple(getattr(self, f) for f in FACTORS), SIZES))

    @property
    def n_abnormal(self) -> int:
        return sum(getattr(self, vital) != level for vital, level in NORMAL.items())

    @property
    def dead(self) -> bool:
        return self.n_abnormal >= 3

    @property
    def discharged(self) -> bool:
        return self.n_abnormal == 0 and not (self.abx or self.vaso or self.vent)


def decode_action(action: int) -> tuple[int, int, int]:
    """Action index -> (abx, vent, vaso), from ``a = 4·abx + 2·vent + vaso``."""
    return tuple(int(v) for v in np.unravel_index(int(action), (2, 2, 2)))


def decode_states(states: np.ndarray) -> dict[str, np.ndarray]:
    """(...) state indices -> {factor: (...) int array}."""
    return dict(zip(FACTORS, np.unravel_index(np.asarray(states, dtype=np.int64), SIZES)))


def state_features(states: np.ndarray) -> np.ndarray:
    """(...) state indices -> (..., 17) float32: one-hot hr (3), sysbp (3), oxy (2), glu (5),
    then the abx, vaso, vent flags and diabetes."""
    f = decode_states(states)
    parts = [np.eye(n, dtype=np.float32)[f[v]] for v, n in (("hr", 3), ("sysbp", 3), ("oxy", 2), ("glu", 5))]
    flags = np.stack([f[k] for k in ("abx", "vaso", "vent", "diabetic")], axis=-1).astype(np.float32)
    return np.concatenate([*parts, flags], axis=-1)



def outcome_masks() -> tuple[np.ndarray, np.ndarray]:
    """(death (S,) bool, discharge (S,) bool)."""
    f = decode_states(np.arange(N_STATES))
    abnormal = sum((f[v] != level).astype(int) for v, level in NORMAL.items())
    treated = (f["abx"] + f["vaso"] + f["vent"]) > 0
    return abnormal >= 3, (abnormal == 0) & ~treated


# --------------------------------------------------------------------------- sampling


def _fluctuate(level: int, top: int, p_down: float, p_up: float, rng: np.random.Generator) -> int:
    u = rng.random()
    if u < p_down:
        return max(level - 1, 0)
    if u < p_down + p_up:
        return min(level + 1, top)
    return level


def simulate_step(patient: Patient, action: int, rng: np.random.Generator) -> Patient:
    """Sample one step: antibiotics, ventilation, vasopressors, then fluctuation of the
    vitals no treatment touched; the next treatment flags are the action's."""
    abx, vent, vaso = decode_action(action)
    hr, sysbp, oxy, glu = patient.hr, patient.sysbp, patient.oxy, patient.glu
    diabetic = patient.diabetic
    touched = {"hr": False, "sysbp": False, "oxy": False, "glu": False}
    if abx:
        if hr == 2 and rng.random() < 0.5:
            hr = 1
        if sysbp == 2 and rng.random() < 0.5:
            sysbp = 1
    elif patient.abx:
        if hr == 1 and rng.random() < 0.1:
            hr = 2
        if sysbp == 1 and rng.random() < 0.1:
            sysbp = 2
    if abx or patient.abx:
        touched["hr"] = touched["sysbp"] = True
    if vent:
        if oxy == 0 and rng.random() < 0.7:
            oxy = 1
    elif patient.vent:
        if oxy == 1 and rng.random() < 0.1:
            oxy = 0
    touched["oxy"] = bool(vent or patient.vent)
    if vaso:
        if not diabetic:
            if rng.random() < 0.7:
                sysbp = min(sysbp + 1, 2)
        else:
            if sysbp == 1 and rng.random() < 0.9:
                sysbp = 2
            elif sysbp == 0:
                u = rng.random()
                sysbp = 1 if u < 0.5 else 2 if u < 0.9 else 0
            if rng.random() < 0.5:
                glu = min(glu + 1, 4)
        touched["sysbp"] = touched["glu"] = True
    elif patient.vaso:
        if rng.random() < (0.05 if diabetic else 0.1):
            sysbp = max(sysbp - 1, 0)
        touched["sysbp"] = True
    if not touched["hr"]:
        hr = _fluctuate(hr, 2, 0.1, 0.1, rng)
    if not touched["sysbp"]:
        sysbp = _fluctuate(sysbp, 2, 0.1, 0.1, rng)
    if not touched["oxy"]:
        oxy = _fluctuate(oxy, 1, 0.1, 0.1, rng)
    if not touched["glu"]:
        p = 0.3 if diabetic else 0.1
        glu = _fluctuate(glu, 4, p, p, rng)
    return replace(patient, hr=hr, sysbp=sysbp, oxy=oxy, glu=glu, abx=abx, vaso=vaso, vent=vent)


def sample_initial(rng: np.random.Generator) -> Patient:
    """Draw diabetes and vitals, all treatments off; redraw everything while terminal."""
    while True:
        diabetic = int(rng.random() < P_DIABETIC)
        patient = Patient(
            diabetic,
            int(rng.choice(3, p=INIT_HR)),
            int(rng.choice(3, p=INIT_SYSBP)),
            int(rng.choice(2, p=INIT_OXY)),
            int(rng.choice(5, p=INIT_GLU[diabetic])),
            0, 0, 0,
        )
        if not (patient.dead or patient.discharged):
            return patient


class SepsisEnv(gym.Env):
    """The sampled simulator. Observations are state indices, actions ``4·abx + 2·vent + vaso``.

    ``reset(options={"state": s})`` starts from state ``s`` instead of the initial draw.
    Reward (:data:`REWARDS` of ``reward``) on entering death or discharge (both terminate),
    else 0; truncated after ``HORIZON`` decisions.
    """

    metadata = {"render_modes": []}

    def __init__(self, reward: str = "discharge"):
        self._death, self._discharge = REWARDS[reward]
        self.observation_space = gym.spaces.Discrete(N_STATES)
        self.action_space = gym.spaces.Discrete(N_ACTIONS)
        self._patient = Patient(0, 1, 1, 1, 2, 0, 0, 0)
        self._t = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options and "state" in options:
            self._patient = Patient.decode(options["state"])
        else:
            self._patient = sample_initial(self.np_random)
        self._t = 0
        return self._patient.encode(), {}

    def step(self, action):
        self._patient = simulate_step(self._patient, int(action), self.np_random)
        self._t += 1
        terminated = self._patient.dead or self._patient.discharged
        reward = self._death if self._patient.dead else self._discharge if self._patient.discharged else 0.0
        truncated = self._t >= HORIZON and not terminated
        return self._patient.encode(), reward, terminated, truncated, {}


def make_gym_env(reward: str = "discharge") -> SepsisEnv:
    return SepsisEnv(reward)


# --------------------------------------------------------------------------- exact model


def _shift(n: int, moves: dict[int, dict[int, float]]) -> np.ndarray:
    """(n, n) stochastic matrix: from level i to j w.p. ``moves[i][j]``, the rest stays at i."""
    M = np.eye(n)
    for i, row in moves.items():
        for j, p in row.items():
            M[i, j] += p
            M[i, i] -= p
    return M


def _fluctuation(n: int, p: float) -> np.ndarray:
    """(n, n): −1 w.p. ``p`` and +1 w.p. ``p``, clipped to 0..n−1."""
    M = (1 - 2 * p) * np.eye(n)
    for i in range(n):
        M[i, max(i - 1, 0)] += p
        M[i, min(i + 1, n - 1)] += p
    return M


def vital_kernels(diabetic: int, previous: tuple[int, int, int], action: int) -> list[np.ndarray]:
    """Per-vital transition matrices [hr (3,3), sysbp (3,3), oxy (2,2), glu (5,5)] of one step.

    previous: the (abx, vaso, vent) flags of the current state. Each matrix is the
    product, in the order the events happen, of every event's branch probabilities;
    the vitals move independently given (diabetes, treatments, action).
    """
    prev_abx, prev_vaso, prev_vent = previous
    abx, vent, vaso = decode_action(action)
    hr, sysbp, oxy, glu = np.eye(3), np.eye(3), np.eye(2), np.eye(5)
    if abx:
        hr = hr @ _shift(3, {2: {1: 0.5}})
        sysbp = sysbp @ _shift(3, {2: {1: 0.5}})
    elif prev_abx:
        hr = hr @ _shift(3, {1: {2: 0.1}})
        sysbp = sysbp @ _shift(3, {1: {2: 0.1}})
    if vent:
        oxy = oxy @ _shift(2, {0: {1: 0.7}})
    elif prev_vent:
        oxy = oxy @ _shift(2, {1: {0: 0.1}})
    if vaso and not diabetic:
        sysbp = sysbp @ _shift(3, {0: {1: 0.7}, 1: {2: 0.7}})
    elif vaso:
        sysbp = sysbp @ _shift(3, {0: {1: 0.5, 2: 0.4}, 1: {2: 0.9}})
        glu = glu @ _shift(5, {i: {i + 1: 0.5} for i in range(4)})
    elif prev_vaso:
        p = 0.05 if diabetic else 0.1
        sysbp = sysbp @ _shift(3, {1: {0: p}, 2: {1: p}})
    if not (abx or prev_abx):
        hr = hr @ _fluctuation(3, 0.1)
    if not (abx or prev_abx or vaso or prev_vaso):
        sysbp = sysbp @ _fluctuation(3, 0.1)
    if not (vent or prev_vent):
        oxy = oxy @ _fluctuation(2, 0.1)
    if not vaso:
        glu = glu @ _fluctuation(5, 0.3 if diabetic else 0.1)
    return [hr, sysbp, oxy, glu]


def transition_matrix() -> np.ndarray:
    """The exact P: (S, A, S) float64."""
    P = np.zeros((2, N_VITALS, 8, N_ACTIONS, 2, N_VITALS, 8))
    for diabetic in range(2):
        for previous in range(8):
            flags = np.unravel_index(previous, (2, 2, 2))  # (abx, vaso, vent)
            for action in range(N_ACTIONS):
                hr, sysbp, oxy, glu = vital_kernels(diabetic, flags, action)
                abx, vent, vaso = decode_action(action)
                following = abx * 4 + vaso * 2 + vent
                vitals = np.kron(np.kron(np.kron(hr, sysbp), oxy), glu)
                P[diabetic, :, previous, action, diabetic, :, following] = vitals
    return P.reshape(N_STATES, N_ACTIONS, N_STATES)


def initial_distribution() -> np.ndarray:
    """(S,) the initial draw conditioned on a non-terminal state (the redraw rule)."""
    init = np.zeros((2, N_VITALS, 8))
    for diabetic, p in ((0, 1 - P_DIABETIC), (1, P_DIABETIC)):
        vitals = np.kron(np.kron(np.kron(INIT_HR, INIT_SYSBP), INIT_OXY), INIT_GLU[diabetic])
        init[diabetic, :, 0] = p * vitals
    init = init.reshape(N_STATES)
    death, discharge = outcome_masks()
    init[death | discharge] = 0.0
    return init / init.sum()


def sepsis_mdp(reward: str = "discharge") -> TabularMDP:
    """The exact MDP: P (S, A, S), R (S, A, S) paid on entering death/discharge (:data:`REWARDS`
    of ``reward``), init, terminal."""
    death, discharge = outcome_masks()
    paid_death, paid_discharge = REWARDS[reward]
    entering = np.where(death, paid_death, np.where(discharge, paid_discharge, 0.0))
    R = np.broadcast_to(entering[None, None, :], (N_STATES, N_ACTIONS, N_STATES))
    return TabularMDP(transition_matrix(), R, initial_distribution(), HORIZON, death | discharge)


class Sepsis(MDPEnvironment):
    horizon = HORIZON
    r_max = 1.0
    feature_dim = FEATURE_DIM
    feature_of = "next-state"
    gym_id = GYM_ID
    trial_memory_mb = 1700  # peak RSS of one trial, benchmarks/trial_memory.py
    defaults = EnvironmentDefaults(transition_model="mlp", labeller="bradley-terry", learner="tabular-dp",
                                   batch_size=100, lambda_T=1.0, lambda_R=1.0)

    readings = {**MDPEnvironment.readings, "reward": tuple(REWARDS)}

    def build_mdp(self) -> TabularMDP:
        return sepsis_mdp(self.reading("reward"))

    def _readings_changed(self) -> None:
        super()._readings_changed()
        self.r_max = max(abs(r) for r in REWARDS[self.reading("reward")])

    def make(self) -> gym.Env:
        return gym.make(self.gym_id, reward=self.reading("reward"))

    def dataset_tag(self, variant: str) -> str:
        """The behaviour is ε-optimal for the reward reading in force: named where not the default."""
        return "" if self.reading("reward") == "discharge" else self.reading("reward")

    def optimal_actions(self) -> np.ndarray:
        """(H, S) exact finite-horizon optimal actions (ties to the lowest action)."""
        mdp = self.tabular_mdp()
        return backward_induction(mdp.P, mdp.expected_reward(), mdp.horizon, mdp.terminal)[0]

    def behaviour(self, variant: str):
        optimal = self.optimal_actions()

        def eps_optimal(observations: list[int], t: int, rng: np.random.Generator) -> int:
            if rng.random() < EPSILON:
                return int(rng.integers(N_ACTIONS))
            return int(optimal[t, observations[-1]])

        return eps_optimal, N_EPISODES

    def features(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        return state_features(next_obs)

    def describe(self, obs) -> str:
        p = Patient.decode(int(obs))
        vitals = ", ".join(
            f"{label} {LEVEL_NAMES[v][getattr(p, v)]}"
            for label, v in (("HR", "hr"), ("SysBP", "sysbp"), ("O2", "oxy"), ("glucose", "glu"))
        )
        on = [name for flag, name in TREATMENT_NAMES.items() if getattr(p, flag)]
        treatment = f"on: {', '.join(on)}" if on else "no treatment"
        return f"{vitals}, {'diabetic' if p.diabetic else 'non-diabetic'}; {treatment}"

    def render_trajectory(self, observations: np.ndarray, actions: np.ndarray) -> str:
        """A table of the vitals (abnormal ones marked) and the treatments given at each step,
        and how the course ended (died: three vitals abnormal; discharged: all normal, off
        treatment)."""
        patients = [Patient.decode(int(s)) for s in observations]
        vitals = ("hr", "sysbp", "oxy", "glu")
        header = ("step", "HR", "SysBP", "O2", "glucose", "on", "then given")
        rows, marked = [], []
        for t, p in enumerate(patients):
            on = [name for flag, name in TREATMENT_NAMES.items() if getattr(p, flag)]
            given = "(end)"
            if t < len(actions):
                flags = dict(zip(("abx", "vent", "vaso"), decode_action(int(actions[t]))))
                given = ", ".join(name for flag, name in TREATMENT_NAMES.items() if flags[flag]) or "nothing"
            rows.append((t, *(LEVEL_NAMES[v][getattr(p, v)] for v in vitals), ", ".join(on) or "-", given))
            marked += [(t, 1 + j) for j, v in enumerate(vitals) if getattr(p, v) != NORMAL[v]]
        last = patients[-1]
        outcome = "died" if last.dead else "discharged" if last.discharged else "still in care"
        diabetic = "diabetic" if patients[0].diabetic else "non-diabetic"
        return (f"<p class=note>{diabetic} patient, {len(actions)} decisions; outcome: {outcome}</p>"
                + html_table(header, rows, marked))


register_gym(GYM_ID, "pbrl_bench_plugins.environments.sepsis:make_gym_env")
