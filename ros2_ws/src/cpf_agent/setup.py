from setuptools import find_packages, setup

package_name = 'cpf_agent'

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
    description='Per-UAV backstepping path following and gamma coordination over a communication graph.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'agent = cpf_agent.agent_node:main',
            'composed_agents = cpf_agent.agents_host:main',
        ],
    },
)
