# SPDX-License-Identifier: Apache-2.0
"""package.xml is well-formed format 3 and agrees with setup.py (xmllint's job, with lxml)."""

import pathlib
import re

from lxml import etree

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_package_xml_is_format_3_and_complete():
    """The manifest parses and has what colcon and rosdep read."""
    tree = etree.parse(str(ROOT / 'package.xml'))
    package = tree.getroot()
    assert package.tag == 'package' and package.get('format') == '3'
    for tag in ('name', 'version', 'description', 'maintainer', 'license'):
        assert package.find(tag) is not None and package.find(tag).text.strip(), tag
    assert package.findtext('name') == 'baxter_dressing'
    assert package.find('export/build_type').text == 'ament_python'
    exec_depends = {element.text for element in package.findall('exec_depend')}
    assert {'rclpy', 'std_msgs', 'geometry_msgs', 'sensor_msgs', 'trajectory_msgs'} <= exec_depends
    assert {'ament_flake8', 'ament_pep257', 'python3-pytest'} <= {
        element.text for element in package.findall('test_depend')}


def test_versions_agree():
    """package.xml and setup.py carry the same version."""
    version = etree.parse(str(ROOT / 'package.xml')).getroot().findtext('version')
    setup = (ROOT / 'setup.py').read_text(encoding='utf-8')
    assert re.search(r"version='([^']+)'", setup).group(1) == version


def test_resource_marker_and_setup_cfg():
    """The ament resource marker exists and scripts install to lib/baxter_dressing."""
    assert (ROOT / 'resource' / 'baxter_dressing').is_file()
    setup_cfg = (ROOT / 'setup.cfg').read_text(encoding='utf-8')
    assert 'script_dir=$base/lib/baxter_dressing' in setup_cfg
    assert 'install_scripts=$base/lib/baxter_dressing' in setup_cfg


# Top-level modules and the rosdep keys that provide them.
ROSDEP_KEYS = {
    'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
    'PIL': 'python3-pil', 'psutil': 'python3-psutil', 'pytest': 'python3-pytest',
    'lxml': 'python3-lxml', 'aiohttp': 'python3-aiohttp', 'numba': 'python3-numba'}
PIP_ONLY = {'pybullet', 'ompl', 'yourdfpy', 'setuptools', 'mcap',  # requirements.txt;
            'mcap_ros2'}  # no rosdep keys
# ros2launch provides the `ros2 launch` command the launch file is for; espeak-ng is the
# program the speech node runs.
NOT_IMPORTED = {'ros2launch', 'espeak-ng'}
OWN = {'baxter_dressing', 'helpers', 'ros_harness', 'system_harness', 'bad_inputs',
       'test_executive', 'jtc_standin', 'contract_driver', 'contract_skeleton', 'cdp'}


def imported(paths):
    """Return the top-level modules imported anywhere in the Python files under ``paths``."""
    import ast
    import sys
    modules = set()
    for path in paths:
        for source in ([path] if path.is_file() else sorted(path.rglob('*.py'))):
            for node in ast.walk(ast.parse(source.read_text(encoding='utf-8'))):
                if isinstance(node, ast.Import):
                    modules.update(alias.name.split('.')[0] for alias in node.names)
                elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                    modules.add(node.module.split('.')[0])
    # A test may import another test module or helper of the folder (test_misunderstanding).
    local = {path.stem for path in (ROOT / 'test').glob('*.py')}
    return {module for module in modules
            if module not in sys.stdlib_module_names and module not in OWN | local}


def test_package_xml_lists_exactly_what_the_code_imports():
    """exec_depend: what the package and launch file import; test_depend: what tests add."""
    package = etree.parse(str(ROOT / 'package.xml')).getroot()
    exec_depends = {element.text for element in package.findall('exec_depend')}
    test_depends = {element.text for element in package.findall('test_depend')}
    runtime = imported([ROOT / 'baxter_dressing', ROOT / 'launch'])
    tests = imported([ROOT / 'test']) - runtime
    wanted_exec = {ROSDEP_KEYS.get(module, module) for module in runtime - PIP_ONLY}
    wanted_test = {ROSDEP_KEYS.get(module, module) for module in tests - PIP_ONLY}
    assert exec_depends - NOT_IMPORTED == wanted_exec
    assert test_depends == wanted_test


def test_the_workspace_requirements_are_the_pip_only_imports_with_the_same_pins():
    """requirements-ros.txt: every import without a rosdep key, pinned as in requirements.txt."""
    def pins(name):
        lines = (ROOT / name).read_text().split('\n')
        return dict(line.split('#')[0].strip().split('==') for line in lines
                    if line.split('#')[0].strip())
    workspace, everything = pins('requirements-ros.txt'), pins('requirements.txt')
    runtime = imported([ROOT / 'baxter_dressing', ROOT / 'launch'])
    wanted = {module.replace('_', '-').replace('mcap-ros2', 'mcap-ros2-support')
              for module in runtime & PIP_ONLY}
    assert set(workspace) == wanted
    assert all(everything[name] == version for name, version in workspace.items())
