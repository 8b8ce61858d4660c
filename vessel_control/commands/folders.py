"""
Output folders of the commands: never written over unasked, never left half made.

A command that writes a folder asks :func:`output_folder` for it: a folder that already
holds results is not reused unless the user says ``--overwrite``; instead the next free
numbered sibling (``results/ellipse.2``, ``.3`` ...) is taken and the command says so.
:class:`CreatedFolder` removes what a failed command created, so that running the same
command again after fixing the mistake starts clean.
"""

import os
import shutil

__all__ = ["CreatedFolder", "output_folder"]


def _holds_results(path):
    return os.path.isdir(path) and any(os.scandir(path))


def output_folder(path, overwrite=False):
    """
    ``(folder, note)``: where to write the results asked for at ``path``.

    Parameters
    ----------
    path : str
        The folder the user named (or the command's default).
    overwrite : bool
        Write into ``path`` even if it holds results (its old contents are removed).

    Returns
    -------
    (str, str or None)
        The folder to use and, when it is not ``path``, a sentence saying why.

    Raises
    ------
    NotADirectoryError
        If ``path`` exists and is a file.

    """
    if os.path.exists(path) and not os.path.isdir(path):
        raise NotADirectoryError(f"{path} exists and is not a folder")
    if not _holds_results(path):
        return path, None
    if overwrite:
        return path, f"{path} held results; --overwrite replaces them"
    number = 2
    while _holds_results(f"{path}.{number}"):
        number += 1
    chosen = f"{path}.{number}"
    return chosen, (f"{path} already holds results; writing {chosen} instead "
                    f"(--overwrite replaces {path})")


class CreatedFolder:
    """
    Make ``path`` on entry; on an exception, remove what this made and restore the rest.

    With ``replace=True`` a folder already at ``path`` is moved aside on entry, removed when
    the block succeeds and put back when it fails, so that a failed command loses nothing.
    """

    def __init__(self, path, replace=False):
        self.path = path
        self.replace = replace
        self._created = None
        self._aside = None

    def __enter__(self):
        if self.replace and os.path.isdir(self.path):
            self._aside = f"{self.path}.replaced-{os.getpid()}"
            os.rename(self.path, self._aside)
        # The outermost folder this makes (runs/ of runs/ellipse-...), to remove on failure.
        self._created = None
        probe = os.path.abspath(self.path)
        while not os.path.exists(probe):
            self._created, probe = probe, os.path.dirname(probe)
        os.makedirs(self.path, exist_ok=True)
        return self.path

    def __exit__(self, kind, value, traceback):
        if kind is None:
            if self._aside is not None:
                shutil.rmtree(self._aside, ignore_errors=True)
            return False
        if self._created is not None:
            shutil.rmtree(self._created, ignore_errors=True)
        if self._aside is not None:
            os.rename(self._aside, self.path)
        return False
