from setuptools import find_packages, setup

package_name = 'heli_campaign'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'distributed', 'PyYAML'],
    zip_safe=True,
    maintainer='heli-ftc developers',
    maintainer_email='heli-ftc@example.com',
    description='A simulation campaign, shared by the graph runner and the pure studies: the '
    'scenario files (which cases run), the engine that runs work units (this process, a process '
    'pool or a Dask cluster), the equal-tuning-effort verdicts on their results; pure Python, no '
    'rclpy.',
    license='Apache-2.0',
)
