# SPDX-License-Identifier: Apache-2.0
"""
Where the package's shared files (config/, urdf/, launch/) are.

In a colcon workspace or a pip install they are in ``share/baxter_dressing`` of an
ament prefix; in a source checkout they sit beside the Python package.
"""

import os
import pathlib

PACKAGE = 'baxter_dressing'


def share_directory():
    """
    Return the package's share directory as a Path.

    ``BAXTER_DRESSING_SHARE`` overrides the lookup; then the ament index (which needs
    ``AMENT_PREFIX_PATH``); then the source checkout this module lives in.
    """
    override = os.environ.get('BAXTER_DRESSING_SHARE')
    if override:
        return pathlib.Path(override)
    checkout = pathlib.Path(__file__).resolve().parents[1]
    if (checkout / 'package.xml').is_file() and (checkout / 'config').is_dir():
        return checkout
    try:
        from ament_index_python.packages import get_package_share_directory
        return pathlib.Path(get_package_share_directory(PACKAGE))
    except (ImportError, LookupError, ValueError):
        pass
    raise FileNotFoundError(
        f'cannot find the share directory of {PACKAGE}: source the workspace (or set '
        f'AMENT_PREFIX_PATH to the install prefix) or set BAXTER_DRESSING_SHARE')


def config_path(*parts):
    """Return the path of a file under config/."""
    return share_directory().joinpath('config', *parts)


def named_config(name, folder):
    """
    Return the YAML file a name stands for: ``config/<folder>/<name>.yaml``.

    A name ending in .yaml or .yml, or an absolute path, is a file already.
    """
    path = pathlib.Path(name)
    if path.suffix in ('.yaml', '.yml') or path.is_absolute():
        return path
    return config_path(folder, f'{name}.yaml')


def urdf_path(name='baxter.urdf'):
    """Return the path of a URDF under urdf/."""
    return share_directory() / 'urdf' / name
