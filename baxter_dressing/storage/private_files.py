# SPDX-License-Identifier: Apache-2.0
"""
Files that hold data about a person: 0600 files in 0700 folders, never overwritten blindly.

Constraint data, episode reports, logs and pictures of a person are health data. Whatever
writes them goes through here: folders are created 0700 (and an existing one is narrowed to
0700), files are created 0600, a new file is opened with O_EXCL and O_NOFOLLOW so that a
file or a symbolic link planted in its place is an error rather than a target.
"""

import os
import pathlib

NOFOLLOW = getattr(os, 'O_NOFOLLOW', 0)
# The umask of every node and tool: what they create is for this user only.
PRIVATE_UMASK = 0o077


def private_directory(path):
    """Create ``path`` (and parents) if needed and make it 0700; return it as a Path."""
    path = pathlib.Path(path)
    path.mkdir(parents=True, exist_ok=True, mode=0o700)
    os.chmod(path, 0o700)
    return path


def write_private_file(folder, name, data, replace=False, own_folder=True):
    """
    Write ``data`` (str or bytes) to ``name`` in ``folder``; return the file's path.

    ``name`` must be a plain file name: nothing is written outside ``folder``. Without
    ``replace`` the file must not exist yet (O_EXCL); with it, an existing regular file is
    replaced atomically (a symbolic link is never followed). With ``own_folder`` the folder
    is the package's own and is made 0700; otherwise (a path a person chose) only missing
    folders are created, 0700.
    """
    if (not isinstance(name, str) or pathlib.Path(name).name != name
            or name in ('', '.', '..') or '\x00' in name):
        raise ValueError(f'{name!r} is not a plain file name')
    folder = pathlib.Path(folder)
    if own_folder:
        private_directory(folder)
    else:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    target = folder / name
    binary = isinstance(data, bytes)
    if replace:
        temporary = folder / f'.{name}.{os.getpid()}.tmp'
        _write(temporary, data, binary, os.O_TRUNC)
        os.replace(temporary, target)
    else:
        _write(target, data, binary, os.O_EXCL)
    return target


def write_private_path(path, data, replace=True):
    """Write ``data`` to a 0600 file at a path a person chose; see write_private_file."""
    path = pathlib.Path(path)
    return write_private_file(path.parent, path.name, data, replace, own_folder=False)


def _write(path, data, binary, extra_flag):
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | NOFOLLOW | extra_flag, 0o600)
    with os.fdopen(descriptor, 'wb' if binary else 'w',
                   **({} if binary else {'encoding': 'utf-8'})) as stream:
        stream.write(data)
