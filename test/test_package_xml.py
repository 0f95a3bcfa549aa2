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
