"""Registers ``hexafly/Altitude-v0`` the moment Gymnasium is imported.

Gymnasium 1.x no longer loads the ``gymnasium.envs`` entry points, so
``gym.make("hexafly/Altitude-v0")`` without ``import hexafly`` would not
find the id. ``hexafly-gym.pth`` (installed beside this file) imports this
module at interpreter start; it costs one entry on ``sys.meta_path`` and
imports nothing. When ``gymnasium`` is first imported, the id is registered
with string entry points, so neither hexafly nor its extension is loaded
until an environment is made. Set ``HEXAFLY_NO_GYM_HOOK=1`` to turn it off.
"""

import os
import sys

ID = "hexafly/Altitude-v0"


def register(gymnasium) -> None:
    """Register the id with ``gymnasium`` unless it is there already."""
    try:
        if ID not in gymnasium.registry:
            gymnasium.register(
                id=ID,
                entry_point="hexafly.gym:AltitudeEnv",
                vector_entry_point="hexafly.gym:AltitudeVectorEnv",
            )
    except Exception:  # noqa: BLE001 - an odd Gymnasium must never break its own import
        pass


class _Finder:
    """A meta-path finder that only watches for the top-level ``gymnasium``."""

    def find_spec(self, name, path=None, target=None):
        if name != "gymnasium":
            return None
        self.remove()
        from importlib.util import find_spec

        spec = find_spec(name)
        loader = getattr(spec, "loader", None)
        if loader is None or not hasattr(loader, "exec_module"):
            return spec
        run = loader.exec_module

        def exec_then_register(module):
            run(module)
            register(module)

        loader.exec_module = exec_then_register
        return spec

    def remove(self) -> None:
        try:
            sys.meta_path.remove(self)
        except ValueError:
            pass


def install() -> None:
    if os.environ.get("HEXAFLY_NO_GYM_HOOK"):
        return
    if "gymnasium" in sys.modules:
        register(sys.modules["gymnasium"])
    elif not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())


install()
