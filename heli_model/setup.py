from setuptools import find_packages, setup

package_name = 'heli_model'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools', 'numpy'],
    zip_safe=True,
    maintainer='heli-ftc developers',
    maintainer_email='heli-ftc@example.com',
    description='2-DOF helicopter model (paper eqs 7-15), plant integrator and IMU model; pure '
    'NumPy, no rclpy.',
    license='Apache-2.0',
)
