from glob import glob
from pathlib import Path
from runpy import run_path

from setuptools import find_packages, setup

# console scripts that hold Ctrl-C back until their stop handlers are in (read that file);
# setuptools' own where the package was copied without the repository (a ROS workspace)
CONSOLE_SCRIPTS = Path(__file__).resolve().parents[1] / 'tools' / 'console_scripts.py'
CMDCLASS = run_path(str(CONSOLE_SCRIPTS))['CMDCLASS'] if CONSOLE_SCRIPTS.is_file() else {}
package_name = 'heli_record'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools', 'rosbags'],
    zip_safe=True,
    maintainer='heli-ftc developers',
    maintainer_email='heli-ftc@example.com',
    description='rosbag2 recorder of every /heli topic and /clock, written with heli_bag.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['heli_record = heli_record.entry:recorder'],
    },
    cmdclass=CMDCLASS,
)
