"""Where the Hydra config tree lies, in a built wheel and in a checkout alike.

The tree's source is the repository's top-level ``conf/``. A wheel carries it inside the package
as ``srs_torchrl/conf`` (``pyproject.toml`` maps ``conf/`` to the package ``srs_torchrl.conf``);
an editable install or a plain checkout has no such copy and reads the top-level ``conf/``, so
an edit there takes effect without a reinstall. Every entry point (``train``, ``audit``) takes
its ``config_path`` from :data:`CONF_DIR`.
"""
from __future__ import annotations

from pathlib import Path

__all__ = ["CONF_DIR", "config_dir"]

_PACKAGE = Path(__file__).resolve().parent


def config_dir() -> str:
    """The absolute path of the directory that holds the root ``config.yaml``.

    The copy inside the package comes first: in a wheel install the package's parent is
    ``site-packages``, where a ``conf/`` of some other distribution may lie. Neither found (a
    broken install): the packaged path, so that Hydra's own error names where it looked.

    Examples:
        >>> from pathlib import Path
        >>> (Path(config_dir()) / "config.yaml").is_file()
        True
    """
    for candidate in (_PACKAGE / "conf", _PACKAGE.parent / "conf"):
        if (candidate / "config.yaml").is_file():
            return str(candidate)
    return str(_PACKAGE / "conf")


#: The config tree of this install (see :func:`config_dir`).
CONF_DIR = config_dir()
