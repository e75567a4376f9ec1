"""pyroswarm: plan drone swarms that put out wildfires (predict-then-optimize, Pan et al.)."""

from __future__ import annotations

import sys

__version__ = "0.1.0"
GYM_ENV_ID = "pyroswarm/FireSwarm-v0"


def _gym_register() -> None:
    from gymnasium.envs.registration import register, registry

    if GYM_ENV_ID not in registry:
        # the factory wraps the env in a TimeLimit of its scenario's horizon, so env.spec.max_episode_steps
        # is the scenario's (a registered number could not be: it differs between scenarios)
        # make_vec's default: N missions whose fire spreads in one batched engine step
        register(
            id=GYM_ENV_ID,
            entry_point="pyroswarm.mission.gym:make_env",
            vector_entry_point="pyroswarm.mission.vector:make_vec_env",
        )


def _register_gymnasium_env() -> None:
    """Make `gymnasium.make("pyroswarm/FireSwarm-v0")` work after `import pyroswarm`, whichever of
    the two is imported first, without importing Gymnasium here: it costs about 0.1 s, which every
    `pyroswarm` command would pay. If Gymnasium is loaded, register now; otherwise register right
    after Gymnasium's own module has run, from a one-shot import hook. Without Gymnasium installed
    nothing happens."""
    if "gymnasium" in sys.modules:
        _gym_register()
        return

    class _Hook:  # a meta path finder (importlib.abc is not imported: it costs more than it saves)
        def find_spec(self, fullname, path, target=None):
            if fullname != "gymnasium":
                return None
            sys.meta_path.remove(self)
            import importlib.util  # here, not at the top: the command's start pays for it otherwise

            spec = importlib.util.find_spec(fullname)
            if spec is None or spec.loader is None:
                return spec
            run = spec.loader.exec_module

            def exec_module(module):
                run(module)
                _gym_register()

            spec.loader.exec_module = exec_module
            return spec

    sys.meta_path.insert(0, _Hook())


_register_gymnasium_env()
