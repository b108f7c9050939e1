from setuptools import find_packages, setup

package_name = 'cpf_mission'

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
    description='The mission node (/cpf/mission: mission, graph, graph-swap service) and the graph-swap client.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'mission = cpf_mission.mission_node:main',
            'set_graph = cpf_mission.set_graph:main',
        ],
    },
)
