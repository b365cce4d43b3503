"""Optional dependencies: import one, or say in one line which extra of vo-gym provides it.

Every optional import of vo-gym goes through :func:`require`, so that a missing package is reported
the same way everywhere (``vo-gym COMMAND: error: ... pip install 'vo-gym[EXTRA]'``) and never as a
traceback.
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["MissingExtraError", "require"]


class MissingExtraError(ImportError):
    """An optional dependency is not installed; the message names the extra that provides it."""


def require(module: str, extra: str, purpose: str, *, package: str | None = None) -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtraError` naming the extra that installs it.

    Args:
        module: the module to import, e.g. ``"pymoo"`` or ``"stable_baselines3"``.
        extra: vo-gym's extra that provides it, e.g. ``"tune"``.
        purpose: what needs it, e.g. ``"the ga tuner"``, for the message.
        package: the distribution name where it differs from the module (``"pyyaml"`` for ``yaml``).
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        name = package or module.split(".")[0]
        raise MissingExtraError(
            f"{purpose} needs {name}, which is not installed: pip install 'vo-gym[{extra}]'"
        ) from exc
