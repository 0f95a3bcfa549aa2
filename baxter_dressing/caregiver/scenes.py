# SPDX-License-Identifier: Apache-2.0
"""
The last scene picture of each person, for the caregiver page: ``<user_id>.png`` in a folder.

No rclpy here. At the end of an episode the caregiver_web node asks arm_sim for a snapshot
(``/arm_sim/snapshot``, whose answer names the PNG it wrote); ``Scenes.keep`` copies that
PNG into the person's picture, but only from the one file it was configured to trust
(arm_sim's ``snapshot_path``), never from whatever path an answer names, and only if it
is a whole PNG of bounded size. ``Scenes.read`` gives the page a person's picture: the user
id is checked (check_user_id: never a path), the file must be a regular file in the folder
(a symbolic link planted there is not followed). Pictures of a person are health data:
the folder is 0700, each picture 0600 (storage/private_files.py).
"""

import os
import pathlib
import stat

from baxter_dressing.core.records import check_user_id, RecordError
from baxter_dressing.storage.private_files import (
    NOFOLLOW, private_directory, write_private_file)

PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
PNG_END = b'\x00\x00\x00\x00IEND\xaeB`\x82'  # the IEND chunk: a PNG written to its end
MAX_SCENE_BYTES = 8 * 1024 * 1024


class SceneError(ValueError):
    """A snapshot that is not taken as a person's picture; the message says why."""


def is_whole_png(data):
    """Return True when ``data`` is a PNG from its signature to its IEND chunk."""
    return (len(data) <= MAX_SCENE_BYTES and data.startswith(PNG_SIGNATURE)
            and data.endswith(PNG_END))


def _read_regular(path):
    """Return a regular file's bytes (at most MAX_SCENE_BYTES + 1), never through a link."""
    descriptor = os.open(path, os.O_RDONLY | NOFOLLOW)
    with os.fdopen(descriptor, 'rb') as handle:
        if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
            raise SceneError(f'{path} is not a regular file')
        return handle.read(MAX_SCENE_BYTES + 1)


class Scenes:
    """The newest scene picture of each person, in one private folder."""

    def __init__(self, folder, source):
        """Keep pictures in ``folder``; take them only from the PNG at ``source``."""
        self.folder = private_directory(folder)
        self.source = pathlib.Path(source).expanduser().absolute()

    def keep(self, user_id, named):
        """
        Make the snapshot an answer ``named`` the picture of ``user_id``; return its version.

        Raise SceneError when ``named`` is not the configured source file or that file is
        not a whole PNG, RecordError for a user id that is none, OSError when unreadable.
        """
        check_user_id(user_id)
        if os.path.realpath(str(named)) != os.path.realpath(str(self.source)):
            raise SceneError(f'the snapshot is {str(named)[:200]!r}, not {str(self.source)!r} '
                             f'(parameter snapshot_path): not taken')
        data = _read_regular(self.source)
        if not is_whole_png(data):
            raise SceneError(f'{self.source} is not a whole PNG of at most '
                             f'{MAX_SCENE_BYTES} bytes')
        write_private_file(self.folder, f'{user_id}.png', data, replace=True)
        return self.version(user_id)

    def _path(self, user_id):
        try:
            check_user_id(user_id)
        except RecordError:
            return None
        return self.folder / f'{user_id}.png'

    def version(self, user_id):
        """Return a number that changes with each new picture of ``user_id``, or None."""
        path = self._path(user_id)
        try:
            status = os.lstat(path) if path is not None else None
        except OSError:
            return None
        if status is None or not stat.S_ISREG(status.st_mode):
            return None
        return status.st_mtime_ns

    def read(self, user_id):
        """Return the PNG bytes of ``user_id``'s picture, or None when there is none."""
        path = self._path(user_id)
        if path is None:
            return None
        try:
            data = _read_regular(path)
        except (OSError, SceneError):
            return None
        return data if is_whole_png(data) else None

    def versions(self):
        """Return {user id: version} of every picture in the folder."""
        found = {}
        for path in self.folder.glob('*.png'):
            version = self.version(path.stem)
            if version is not None:
                found[path.stem] = version
        return found
