from glob import glob

from setuptools import find_packages, setup

package_name = 'thickwrap_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.csv')),
        ('share/' + package_name + '/config/targets', glob('config/targets/*.csv')),
        ('share/' + package_name + '/launch', glob('launch/*.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ThickWrap developers',
    maintainer_email='dev@thickwrap.org',
    description='Continuous thick-muscle wrapping for ROS 2',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'thickwrap_node = thickwrap_ros.ros.node:main',
            'abduction_source = thickwrap_ros.ros.source:main',
            'emg_envelope = thickwrap_ros.ros.emg_envelope:main',
        ],
    },
)
