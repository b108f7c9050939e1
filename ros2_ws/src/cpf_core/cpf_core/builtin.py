"""The built-in scenario files, ``cpf_core/scenarios/<name>.yaml``, as parsed YAML (pure module).

``paper.yaml`` is the paper's Sec. VIII and the base of every scenario: cpf_core.scenario merges a
user's file over it and validates the result, and a section's own parser reads its defaults from it
(``CommSettings.paper()``). This module only finds and reads the files: it imports no other module
of cpf_core, so that every module can take the paper's values from here without an import cycle.
"""
from __future__ import annotations

import copy
import functools
import os

import yaml

__all__ = ['builtin_scenario_path', 'paper_document']


def builtin_scenario_path(name: str = 'paper') -> str:
    """The path of the built-in scenario file ``name`` (it may not exist)."""
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), 'scenarios', f'{name}.yaml')


@functools.lru_cache(maxsize=1)
def _paper_document() -> dict:
    with open(builtin_scenario_path('paper'), encoding='utf-8') as f:
        return yaml.safe_load(f)


def paper_document() -> dict:
    """paper.yaml as parsed YAML, not validated (a copy: the file is read once)."""
    return copy.deepcopy(_paper_document())
