from setuptools import find_packages, setup

package_name = 'cpf_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='CPF maintainers',
    maintainer_email='cpf-maintainers@example.com',
    description='Physics of N multirotors carrying a suspended point-mass load on wires (Udwadia-Kalaba), as a ROS 2 node.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'sim = cpf_sim.sim_node:main',
            'inject_fault = cpf_sim.inject_fault:main',
        ],
    },
)
