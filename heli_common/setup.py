from glob import glob

from setuptools import find_packages, setup

package_name = 'heli_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
    ],
    install_requires=['setuptools', 'numpy', 'PyYAML'],
    zip_safe=True,
    maintainer='heli-ftc developers',
    maintainer_email='heli-ftc@example.com',
    description='Shared helpers of heli-ftc: parameter files, message conversion, '
    'process and domain handling.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [],
    },
)
