"""Register ``parkrangers/Drones-v0`` with Gymnasium in every interpreter, without ``import envs``.

Gymnasium 1.x has no plugin entry points, so ``gymnasium.make("parkrangers/Drones-v0")`` in a
fresh interpreter would not find the id. The installed package therefore carries a start-up
file, ``parkrangers-gymnasium.pth`` (written by :class:`envs.build_hook.BuildPy`), which runs
this module's source when Python starts. It costs one entry in ``sys.meta_path`` and imports
nothing but ``sys``: when (and only if) ``gymnasium`` is imported, the id is registered right
after Gymnasium's own environments, with the entry point given as a string, so ``envs`` itself
is imported only by ``gymnasium.make``. Any failure here is swallowed: a broken hook must never
stop an interpreter from starting.

This file uses the standard library only and must stay so (it runs before site-packages are
fully set up, in every Python process of the environment).
"""

import sys

GYM_ID = "parkrangers/Drones-v0"
ENTRY_POINT = "envs.gym_env:DronesGymEnv"
MAX_EPISODE_STEPS = 2400  # ``envs.config.EnvConfig().max_steps``; tests keep the two equal


def register(gymnasium) -> None:
    """Register :data:`GYM_ID` with an imported ``gymnasium`` unless it is there already
    (``import envs`` calls it too: one registration for both routes).
    """
    if GYM_ID not in gymnasium.envs.registry:
        gymnasium.register(id=GYM_ID, entry_point=ENTRY_POINT, max_episode_steps=MAX_EPISODE_STEPS)


def _register_quietly(gymnasium) -> None:
    """:func:`register` from the start-up hook: a failure must not break the user's import."""
    try:  # noqa: SIM105 - contextlib would be one more import at every start-up
        register(gymnasium)
    except Exception:  # noqa: BLE001 - never break the user's import of gymnasium
        pass


class GymnasiumFinder:
    """A one-shot ``sys.meta_path`` finder: finds ``gymnasium`` with the remaining finders and
    wraps its loader so that :func:`register` runs once the module has executed.
    """

    @classmethod
    def find_spec(cls, name, path=None, target=None):  # noqa: D102 - importlib protocol
        if name != "gymnasium":
            return None
        if cls in sys.meta_path:  # one shot: gymnasium is imported once
            sys.meta_path.remove(cls)
        try:
            import importlib.util

            spec = importlib.util.find_spec(name)
            loader = getattr(spec, "loader", None)
            run = getattr(loader, "exec_module", None)
            if run is None:
                return spec

            def exec_module(module) -> None:
                run(module)
                _register_quietly(module)

            loader.exec_module = exec_module  # this loader instance serves gymnasium only
            return spec
        except Exception:  # noqa: BLE001 - fall back to the normal import
            return None


def install() -> None:
    """Register now if ``gymnasium`` is already imported, else when it is."""
    if "gymnasium" in sys.modules:
        _register_quietly(sys.modules["gymnasium"])
    elif not any(_is_hook(f) for f in sys.meta_path):  # a .pth may run twice (lib64 symlink)
        sys.meta_path.insert(0, GymnasiumFinder)


def _is_hook(finder) -> bool:
    """Whether ``finder`` is this hook's finder (from any run of the source)."""
    name = (getattr(finder, "__module__", None), getattr(finder, "__qualname__", None))
    return name == (GymnasiumFinder.__module__, GymnasiumFinder.__qualname__)


if __name__ == "parkrangers_gymnasium_hook":  # run from the .pth start-up file
    install()
