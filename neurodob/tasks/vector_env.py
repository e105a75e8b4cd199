"""N cars in one process: a Gymnasium ``VectorEnv`` of a lane-keeping task, and a batched array API.

>>> import numpy as np
>>> from neurodob.tasks.vector_env import LaneKeepingVectorEnv
>>> vec = LaneKeepingVectorEnv("map2", num_envs=64, task_kwargs={"time_limit": 20.0})
>>> obs, info = vec.reset(seed=0)                     # car i seeded with 0 + i
>>> obs, reward, terminated, truncated, info = vec.step(np.zeros((64, 1)))

Each car is a lane-keeping task (:class:`neurodob.tasks.lane_keeping.LaneKeeping`) on its own
:class:`~neurodob.tasks.lane_keeping.Physics` (the cars share one compiled ``MjModel``, each with its own
``MjData`` and plant state). A step runs, car by car, exactly what ``dm_control.rl.control.Environment.step``
runs for one car (the task's ``before_step``, ``Physics.step``, ``get_reward``, the observation, the time limit,
``get_termination``), with no ``TimeStep`` or observation dict in between: the flat observation of every car is
written straight into one (N, D) array. So car i's episode equals, bit for bit, the episode of a single
:class:`~neurodob.tasks.gym_env.LaneKeepingGymEnv` reset with car i's seed and given car i's actions
(``tests/test_vector_env.py``).

Spaces: ``single_observation_space`` and ``single_action_space`` are the single task's (the Gymnasium
adapter's Box of the flat observation, and the action spec); ``observation_space`` and ``action_space`` their
batches, shape (N, D) and (N, A). Every task option works (``task_kwargs`` as for :func:`neurodob.tasks.load`:
``normalised_action``, ``longitudinal_control``, ``sensors``, ``preview_window_steps`` ...).

Seeds: ``reset(seed=s)`` seeds car i's task with ``numpy.random.RandomState(s + i)`` (Gymnasium's convention
for vector envs); ``reset(seed=[s_0, ..., s_{N-1}])`` gives each car its own; without a seed the cars continue
their streams (from ``task_kwargs["random"] + i`` when that is an integer, else fresh entropy).

Autoreset (``metadata["autoreset_mode"]``: Gymnasium's ``NEXT_STEP``): a car whose episode ended on the last
step is reset by the next :meth:`step`, which ignores its action and returns its first observation with
reward 0, ``terminated`` and ``truncated`` False. The episode seed continues the car's stream, as a single
env's ``reset()`` without a seed. ``terminated``: the episode ended with discount 0 (left the lane, diverged,
stopped); ``truncated``: with discount 1 (the time limit or the end of the road).

Cost (:func:`measure_overhead`: thread CPU time, map2, alternating chunks on a shared 2-core machine at load
6-10): a car-step of :meth:`step_arrays` takes 1.10-1.12x a bare ``Plant.step`` + ``Plant.observation`` of the
same plants at N = 64 (1.19x at N = 8). The lean loop inlines the task's hooks for the nine plain observations
without sensors or an acceleration command; other options take the general loop (the task's own hooks per
car). A reset (autoreset included) costs about 0.3 ms; on ``random_road`` it also builds the car on its new
road (a new MuJoCo model, about half a second).

Batched array API: :meth:`step_arrays` (the same as :meth:`step` without the info dict), :meth:`signals`
(the (N, :data:`neurodob.signals.N_OBS`) signals neurodob controllers read, through the task's sensors),
:meth:`termination_reasons`, :meth:`episode_started`, and :attr:`physics` / :attr:`tasks`, the cars themselves.

neurodob controllers, one per car (:class:`VectorControllerPolicy`; each reset when its car's episode begins)::

    policy = vec.controller_policy([make_controller("lqr", plant=vec.physics[0].plant.cfg) for _ in range(64)])
    obs, _ = vec.reset(seed=0)
    for _ in range(1000):
        obs, reward, terminated, truncated, _ = vec.step(policy())
"""
from __future__ import annotations

import copy
import math

import numpy as np

from neurodob import signals as S
from neurodob.errors import InputError, show_value
from neurodob.sim.termination import Termination, left_lane
from neurodob.tasks.lane_keeping import _LN10, _OBS_TAKE, _REWARD_E_PSI_RAD, _REWARD_E_Y_M
from neurodob.vehicle.plant import PlantDivergence

try:
    import gymnasium as gym
    from gymnasium import spaces
    from gymnasium.vector import AutoresetMode
    from gymnasium.vector.utils import batch_space
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("neurodob.tasks.vector_env needs gymnasium: pip install -e '.[gym]' in the neurodob clone") \
        from exc

__all__ = ["LaneKeepingVectorEnv", "VectorControllerPolicy", "MAX_NUM_ENVS", "measure_overhead"]

MAX_NUM_ENVS = 4096   # cars in one process


class LaneKeepingVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` cars on ``tasks.load(domain, task_name, task_kwargs)``, stepped in one loop (module doc)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, task_name: str = "map2", num_envs: int = 8, domain: str = "lane_keeping",
                 task_kwargs: dict | None = None):
        from neurodob import tasks

        if (isinstance(num_envs, (bool, np.bool_)) or not isinstance(num_envs, (int, np.integer))
                or not 1 <= num_envs <= MAX_NUM_ENVS):
            raise InputError(f"num_envs = {show_value(num_envs)} is out of range; allowed an integer in "
                             f"[1, {MAX_NUM_ENVS}]")
        task_kwargs = dict(task_kwargs or {})
        base_random = task_kwargs.pop("random", None)
        env = tasks.load(domain, task_name, task_kwargs=task_kwargs)
        self.num_envs = n = int(num_envs)
        self.task_name = task_name
        # car 0 is the loaded environment's; the others copy its physics (sharing the MjModel) and its task
        # (not yet in an episode: its state is its options and its random stream, replaced below)
        self.physics = [env.physics] + [env.physics.copy(share_model=True) for _ in range(n - 1)]
        self.tasks = [env.task] + [copy.deepcopy(env.task) for _ in range(n - 1)]
        seeded = isinstance(base_random, (int, np.integer)) and not isinstance(base_random, bool)
        for i, task in enumerate(self.tasks):
            task._random = np.random.RandomState(int(base_random) + i if seeded else None)
        self._n_sub_steps = env._n_sub_steps
        self._step_limit = env._step_limit     # dm_control's: time_limit / control timestep
        self.control_timestep_s = env.control_timestep()
        a = env.action_spec()
        self.single_action_space = spaces.Box(low=np.asarray(a.minimum, np.float64).reshape(a.shape),
                                              high=np.asarray(a.maximum, np.float64).reshape(a.shape),
                                              dtype=np.float64)
        d = env.task.observation_size
        self.single_observation_space = spaces.Box(-np.inf, np.inf, shape=(d,), dtype=np.float64)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._action_shape = (n,) + tuple(a.shape)
        self._obs = np.zeros((n, d))
        self._rows = list(self._obs)                 # row views: each car writes its observation in place
        self._steps = [0] * n
        self._needs_reset = [True] * n
        self._started = [False] * n     # cars whose episode began at the last reset()/step()
        # per car, the bound methods of one step (no attribute lookups in the loop)
        self._cars = [(t.before_step, p.step, t.get_reward, t.observation_vector, t.get_termination, p, row)
                      for t, p, row in zip(self.tasks, self.physics, self._rows)]
        # the lean loop (:meth:`_step_lean`) for the nine plain observations without sensors or an acceleration
        # command, the common case: the task's hooks inlined, the observations taken in one batch
        t0 = env.task
        self._lean = (t0._plain and t0._sensor_cfg is None and not t0.longitudinal_control
                      and self._n_sub_steps == env.physics.plant.n_substeps)
        self._normalised = t0.normalised_action
        self._lean_cars = list(zip(self.physics, self.tasks))

    # ----------------------------------------------------------------------------------------------------------
    def _reset_car(self, i: int) -> None:
        task, physics = self.tasks[i], self.physics[i]
        with physics.reset_context():           # as dm_control's Environment.reset
            task.initialize_episode(physics)
        task.observation_vector(physics, out=self._rows[i])
        self._steps[i] = 0
        self._needs_reset[i] = False
        self._started[i] = True

    def reset(self, *, seed=None, options: dict | None = None):
        """Reset the cars (``options={"reset_mask": mask}``: only those where ``mask`` is True); ``seed``: an
        integer s (car i gets s + i), a sequence of N seeds (None entries keep that car's stream), or None.
        Returns ``(observations (N, D), {})``."""
        n = self.num_envs
        mask = np.ones(n, bool) if not options or options.get("reset_mask") is None else \
            np.asarray(options["reset_mask"], bool).reshape(n)
        if seed is not None:
            seeds = ([int(seed) + i for i in range(n)] if isinstance(seed, (int, np.integer)) else list(seed))
            if len(seeds) != n:
                raise InputError(f"reset(seed=...): {len(seeds)} seeds for {n} cars; give one integer or {n} seeds")
            for task, s in zip(self.tasks, seeds):
                if s is not None:
                    task._random = np.random.RandomState(int(s))
        for i in range(n):
            if mask[i]:
                self._reset_car(i)
        return self._obs.copy(), {}

    def step_arrays(self, actions):
        """One control step of every car: ``actions`` (N, A) -> ``(observations (N, D), rewards (N,),
        terminated (N,), truncated (N,))``, fresh arrays (autoreset as in the module doc)."""
        acts = np.asarray(actions, dtype=np.float64)
        if acts.shape != self._action_shape:
            if acts.size != int(np.prod(self._action_shape)):
                raise InputError(f"actions must have shape {self._action_shape} (cars x action entries); "
                                 f"got {acts.shape}")
            acts = acts.reshape(self._action_shape)
        self._started = [False] * self.num_envs
        if self._lean:
            return self._step_lean(acts)
        n = self.num_envs
        rewards = [0.0] * n
        terminated = [False] * n
        truncated = [False] * n
        steps, needs_reset, limit, nsub = self._steps, self._needs_reset, self._step_limit, self._n_sub_steps
        i = 0
        for (before, step, get_reward, observe, get_termination, physics, row), a in zip(self._cars, acts):
            if needs_reset[i]:
                self._reset_car(i)
                i += 1
                continue
            before(a, physics)
            step(nsub)
            rewards[i] = get_reward(physics)
            observe(physics, row)
            k = steps[i] = steps[i] + 1
            discount = 1.0 if k >= limit else get_termination(physics)
            if discount is not None:
                needs_reset[i] = True
                if discount == 0.0:
                    terminated[i] = True
                else:
                    truncated[i] = True
            i += 1
        return self._obs.copy(), np.array(rewards), np.array(terminated), np.array(truncated)

    def _step_lean(self, acts: np.ndarray):
        """:meth:`step_arrays` with ``LaneKeeping.before_step``, ``Physics.step``, ``get_reward``,
        ``get_termination`` and the observation inlined (the same arithmetic, line for line, and the same
        physics state left behind; ``tests/test_vector_env.py`` holds it equal to single envs bit for bit) and
        one (N, 15) -> (N, 9) take for all the observations."""
        n = self.num_envs
        rewards = [0.0] * n
        terminated = [False] * n
        truncated = [False] * n
        vals = [None] * n
        steps, needs_reset, limit = self._steps, self._needs_reset, self._step_limit
        normalised = self._normalised
        isfinite = math.isfinite
        exp = math.exp
        EY, EPSI = S.E_Y, S.E_PSI
        i = 0
        for (physics, task), u in zip(self._lean_cars, acts.reshape(n).tolist()):
            if needs_reset[i]:
                self._reset_car(i)
                vals[i] = physics._vals
                i += 1
                continue
            # LaneKeeping.before_step
            if not isfinite(u):
                task.before_step(np.array([u]), physics)   # raises its InputError
            lim = physics.plant.max_steer_rad
            if normalised:
                u = (1.0 if u > 1.0 else (-1.0 if u < -1.0 else u)) * lim
            u = physics._steer_cmd = lim if u > lim else (-lim if u < -lim else u)
            # Physics.step of one control period (the lean loop runs only with nsub == n_substeps)
            reason = physics.termination_reason
            if reason is None:
                plant = physics.plant
                try:
                    plant.step(u)
                except PlantDivergence as exc:
                    reason = physics.termination_reason = Termination.DIVERGED
                    physics.termination_detail = str(exc)
                else:
                    new = physics._scratch
                    plant.observation(new, physics._preview_m)
                    v = new.tolist()
                    if not isfinite(sum(v)) and not np.isfinite(new).all():
                        reason = physics.termination_reason = Termination.DIVERGED
                        physics.termination_detail = f"non-finite observation at t = {plant.time_s:.2f} s"
                    else:
                        physics._scratch = physics._signals
                        physics._signals = new
                        physics._vals = v
                        physics._n_steps += 1
            v = vals[i] = physics._vals
            # LaneKeeping.get_reward
            if reason is Termination.DIVERGED:
                rewards[i] = 0.0
            else:
                ey = v[EY] / _REWARD_E_Y_M
                ep = v[EPSI] / _REWARD_E_PSI_RAD
                rewards[i] = exp(-_LN10 * (ey * ey + ep * ep))
            k = steps[i] = steps[i] + 1
            if k >= limit:
                discount = 1.0
            elif reason is not None:            # LaneKeeping.get_termination
                discount = 0.0
            elif left_lane(v[EY], task._lane_limit_m):
                physics.termination_reason = Termination.LEFT_LANE
                discount = 0.0
            elif physics.plant.road_done:
                physics.termination_reason = Termination.END_OF_ROAD
                discount = 1.0
            else:
                i += 1
                continue
            needs_reset[i] = True
            if discount == 0.0:
                terminated[i] = True
            else:
                truncated[i] = True
            i += 1
        obs = np.array(vals)[:, _OBS_TAKE]
        self._obs[:] = obs
        return obs, np.array(rewards), np.array(terminated), np.array(truncated)

    def step(self, actions):
        """Gymnasium's ``VectorEnv.step``: :meth:`step_arrays` and an empty info dict."""
        obs, rew, term, trunc = self.step_arrays(actions)
        return obs, rew, term, trunc, {}

    # ----------------------------------------------------------------------------------------------------------
    def signals(self) -> np.ndarray:
        """(N, :data:`neurodob.signals.N_OBS`): the signals vector each car's controller reads (through the
        task's sensors; the exact state under ``ideal``)."""
        out = np.empty((self.num_envs, S.N_OBS))
        for i, (task, physics) in enumerate(zip(self.tasks, self.physics)):
            out[i] = task.signals_seen(physics)
        return out

    def episode_started(self) -> np.ndarray:
        """(N,) bool: the cars whose episode began at the last :meth:`reset` or :meth:`step` (autoreset)."""
        return np.array(self._started)

    def controller_policy(self, controllers) -> "VectorControllerPolicy":
        """N neurodob controllers (one per car) as a policy of this env (:class:`VectorControllerPolicy`)."""
        return VectorControllerPolicy(self, controllers)

    def termination_reasons(self) -> list:
        """Each car's ``physics.termination_reason`` (None while its episode runs)."""
        return [p.termination_reason for p in self.physics]

    def close_extras(self, **kwargs) -> None:
        """Drop the cars (Gymnasium's ``close`` calls this once)."""
        self.physics, self.tasks, self._cars, self._lean_cars, self._rows = [], [], [], [], []


class _Car:
    """One car of a vector env in the shape :class:`neurodob.tasks.ControllerPolicy` reads (task, physics,
    action spec)."""

    def __init__(self, task, physics):
        self.task, self.physics = task, physics

    def action_spec(self):
        return self.task.action_spec(self.physics)


class VectorControllerPolicy:
    """``controllers[i]`` drives car i of ``vec`` (a :class:`LaneKeepingVectorEnv`): call it after each
    ``reset()``/``step()`` for the (N, A) actions. Each car's controller is reset (``reset(road, seed)``, the
    seed the car's task drew: ``task.episode_seed``) when its episode begins, autoresets included, and reads
    what the car's sensors report, with the task's action scale (:class:`neurodob.tasks.ControllerPolicy`, per
    car). A car that has just ended gets an action too, which the next step ignores (it resets that car)."""

    def __init__(self, vec: LaneKeepingVectorEnv, controllers):
        from neurodob.tasks.episode import ControllerPolicy

        controllers = list(controllers)
        if len(controllers) != vec.num_envs:
            raise InputError(f"{len(controllers)} controllers for {vec.num_envs} cars: give one per car")
        if len({id(c) for c in controllers}) != len(controllers):
            raise InputError("controllers: one object per car (a controller keeps its own state between steps)")
        self.vec = vec
        self.policies = [ControllerPolicy(_Car(t, p), c) for t, p, c in zip(vec.tasks, vec.physics, controllers)]

    def __call__(self) -> np.ndarray:
        started = self.vec._started
        out = []
        for i, policy in enumerate(self.policies):
            if started[i]:
                policy.reset(None)
            out.append(policy())
        return np.array(out)


def measure_overhead(num_envs: int = 64, task_name: str = "map2", chunk_steps: int = 20, repeats: int = 5,
                     timer=None) -> dict:
    """The vector env's cost per car-step against the bare plant: ``repeats`` alternating chunks of
    ``chunk_steps`` batched steps of :meth:`LaneKeepingVectorEnv.step_arrays` and of ``Plant.step`` +
    ``Plant.observation`` on the same N plants, under a proportional steering law (numpy, once per batch).

    Returns ``vector_us`` and ``plant_us`` (the median per car-step [us]), their ``*_spread_us`` (max - min
    over the repeats), ``overhead_ratio`` (the ratio of the medians) and ``ratios`` (each repeat's own). ``timer`` defaults to
    ``time.thread_time`` (this thread's CPU time: the least disturbed by other processes on a shared machine).
    """
    import statistics
    import time

    timer = timer or time.thread_time
    vec = LaneKeepingVectorEnv(task_name, num_envs=num_envs, task_kwargs={"random": 0})
    obs, _ = vec.reset(seed=0)
    plants = [p.plant for p in vec.physics]
    sig = [p.signals() for p in vec.physics]
    n = vec.num_envs

    def vector():
        nonlocal obs
        t = timer()
        for _ in range(chunk_steps):
            obs = vec.step_arrays(-0.2 * obs[:, 0:1] - 1.0 * obs[:, 2:3])[0]
        return (timer() - t) / (chunk_steps * n)

    def bare():
        t = timer()
        for _ in range(chunk_steps):
            for plant, o in zip(plants, sig):
                plant.step(-0.2 * o[0] - 1.0 * o[2])
                plant.observation(o)
        return (timer() - t) / (chunk_steps * n)

    vector(), bare()    # warm
    v, b = [], []
    for _ in range(repeats):
        v.append(vector())
        b.append(bare())
    vm, bm = statistics.median(v), statistics.median(b)
    return {"num_envs": n, "vector_us": vm * 1e6, "plant_us": bm * 1e6, "vector_spread_us": (max(v) - min(v)) * 1e6,
            "plant_spread_us": (max(b) - min(b)) * 1e6, "overhead_ratio": vm / bm,
            "ratios": [x / y for x, y in zip(v, b)]}
