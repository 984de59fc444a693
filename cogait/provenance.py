"""What made a result: cogait's version, the git commit of the checkout it ran from, and the resolved configuration.

Every JSON file cogait writes starts with :func:`stamp`, so that a number can be traced to the code and the
scenario that produced it.
"""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

from cogait import __version__

_PACKAGE = Path(__file__).resolve().parent


@functools.cache
def git_commit() -> str | None:
    """The commit of the git checkout cogait runs from (with "-dirty" when tracked files differ from it), or None
    when it does not run from one (an installed wheel) or git is missing."""
    def git(*args: str) -> str:
        done = subprocess.run(["git", "-C", str(_PACKAGE), *args], capture_output=True, text=True, timeout=10,
                              check=True)
        return done.stdout.strip()

    try:
        if Path(git("rev-parse", "--show-toplevel")) != _PACKAGE.parent:
            return None  # cogait is inside someone else's repository, not its own checkout
        commit = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no", "--", str(_PACKAGE))
    except (OSError, subprocess.SubprocessError):
        return None
    return commit + ("-dirty" if dirty else "")


def stamp(config: dict) -> dict:
    """{"cogait_version", "git_commit", "config"}: the head of every JSON cogait writes."""
    return {"cogait_version": __version__, "git_commit": git_commit(), "config": config}
