from setuptools import find_packages, setup

package_name = 'heli_bag'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy', 'rosbags', 'ruamel.yaml'],
    zip_safe=True,
    maintainer='heli-ftc developers',
    maintainer_email='heli-ftc@example.com',
    description='The rosbag2 formats of heli-ftc bags (MCAP and sqlite3): writing with durable '
    'flushes, reading (fast columnar readers and playback sources), repairing after a crash, the '
    "typestore of the graph's types; one error root; pure Python, no rclpy.",
    license='Apache-2.0',
)
