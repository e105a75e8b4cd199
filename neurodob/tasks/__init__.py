"""The neurodob task suite: dm_control domains discovered like ``dm_control.suite``.

>>> from neurodob import tasks
>>> env = tasks.load("lane_keeping", "map2", task_kwargs={"random": 0})
>>> ts = env.reset()
>>> ts = env.step([0.01])          # road-wheel angle [rad]

Every domain module listed in ``_DOMAINS`` defines ``SUITE`` (a
:class:`dm_control.utils.containers.TaggedTasks`) and ``TASK_PARAMETERS`` (the keyword arguments its
factories' ``**task_kwargs`` pass on to the Task); its task factories take ``time_limit``, ``random``,
``environment_kwargs`` and their own keyword arguments (``plant=...``, ``preview_s=...``,
``normalised_action=True``), passed through ``task_kwargs``; :func:`load` refuses any other name.
Tags: ``paper`` (the paper's maps), ``robustness``, ``speed``, ``generalisation``, ``road3d``,
``benchmarking`` for the ``*_normalised`` tasks only (actions in [-1, 1], random start: dm_control's
convention), and ``deterministic`` (:data:`DETERMINISTIC`) for the 12 tasks whose episodes, with the default
options, do not depend on the seed (every episode the same run: evaluate them once, or pass
``random_start=True``). The authoritative answer for a loaded task, options included, is
``env.task.deterministic``.

A neurodob controller drives an episode with :func:`run_episode` (or step by step with
:class:`ControllerPolicy`)::

    env = tasks.load("lane_keeping", "map2_normalised", task_kwargs={"random": 0})
    result = tasks.run_episode(env, make_controller("lqr", plant=env.physics.plant.cfg), seed=0)

:mod:`neurodob.tasks.vector_env` runs N cars in one process behind Gymnasium's ``VectorEnv``.

Importing this package chooses a rendering backend only where none is chosen and none can work
otherwise: ``MUJOCO_GL=egl`` when ``MUJOCO_GL`` is unset and no display is present (``DISPLAY`` or
``WAYLAND_DISPLAY``), so ``physics.render`` works on headless machines and ``dm_control.viewer`` on a
desktop.
"""
from __future__ import annotations

import collections
import inspect

from neurodob.gl import choose_backend

choose_backend()   # the one MUJOCO_GL rule (neurodob.gl): egl only when unset and no display is present


# The domains, imported explicitly as dm_control.suite does: each module defines ``SUITE``.
# (``neurodob.tasks.gym_env``, the Gymnasium adapter, is not a domain and is imported only by its users.)
from neurodob.tasks import lane_keeping  # noqa: E402
from neurodob.tasks.episode import ControllerPolicy, run_episode  # noqa: E402

_DOMAINS = {"lane_keeping": lane_keeping}
ALL_TASKS = tuple((d, t) for d, mod in sorted(_DOMAINS.items()) for t in mod.SUITE)
TASKS_BY_DOMAIN = collections.OrderedDict(
    (d, tuple(mod.SUITE)) for d, mod in sorted(_DOMAINS.items()))


def _tagged(tag: str) -> tuple:
    return tuple((d, t) for d, mod in sorted(_DOMAINS.items()) for t in mod.SUITE.tagged(tag))


ALL_TAGS = tuple(sorted({tag for mod in _DOMAINS.values() for tag in mod.SUITE.tags()}))
TASKS_BY_TAG = collections.OrderedDict((tag, _tagged(tag)) for tag in ALL_TAGS)
PAPER = _tagged("paper")
BENCHMARKING = _tagged("benchmarking")
ROBUSTNESS = _tagged("robustness")
SPEED = _tagged("speed")
GENERALISATION = _tagged("generalisation")
ROAD3D = _tagged("road3d")
DETERMINISTIC = _tagged("deterministic")   # tasks whose episodes ignore the seed (default options)


def _listing() -> str:
    return "; ".join(f"{d}: {', '.join(ts)}" for d, ts in TASKS_BY_DOMAIN.items())


def load(domain_name: str, task_name: str, task_kwargs: dict | None = None,
         environment_kwargs: dict | None = None, visualize_reward: bool = False):
    """The :class:`dm_control.rl.control.Environment` of ``task_name`` in ``domain_name``.

    ``task_kwargs`` go to the task factory (e.g. ``{"random": 0, "time_limit": 5.0, "plant": "nominal"}``);
    ``environment_kwargs`` to the Environment. Unknown names raise ``ValueError`` listing what exists.
    """
    if visualize_reward:
        raise ValueError("visualize_reward is not supported by the neurodob tasks")
    from neurodob.errors import InputError

    if domain_name not in _DOMAINS:
        raise InputError(f"unknown domain {domain_name!r}; domains and tasks: {_listing()}")
    suite = _DOMAINS[domain_name].SUITE
    if task_name not in suite:
        raise InputError(f"unknown task {task_name!r} in domain {domain_name!r}; tasks: {', '.join(suite)}")
    task_kwargs = dict(task_kwargs or {})
    if environment_kwargs is not None:
        task_kwargs["environment_kwargs"] = environment_kwargs
    factory = suite[task_name]
    allowed = _accepted_kwargs(factory, _DOMAINS[domain_name])
    unknown = sorted(set(task_kwargs) - allowed)
    if unknown:
        raise InputError(f"{domain_name}/{task_name}: unknown task_kwargs {unknown}; allowed: {sorted(allowed)}")
    return factory(**task_kwargs)


def _accepted_kwargs(factory, domain) -> set:
    """The keyword arguments ``factory`` takes: its named parameters, plus, when it passes ``**task_kwargs``
    on to the domain's Task, the domain's ``TASK_PARAMETERS`` (what that Task's constructor accepts)."""
    params = inspect.signature(factory).parameters
    named = {n for n, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    if any(p.kind is p.VAR_KEYWORD for p in params.values()):
        named |= set(domain.TASK_PARAMETERS)
    return named


__all__ = ["load", "run_episode", "ControllerPolicy", "ALL_TASKS", "TASKS_BY_DOMAIN", "ALL_TAGS", "TASKS_BY_TAG",
           "PAPER", "BENCHMARKING", "ROBUSTNESS", "SPEED", "GENERALISATION", "ROAD3D", "DETERMINISTIC"]
