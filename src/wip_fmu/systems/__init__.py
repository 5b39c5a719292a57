"""The closed loops a scenario runs on, as registered templates (:mod:`.template`); the paper's two
(:mod:`.paper`) are registered on import."""

from . import paper
from .template import TEMPLATES, Design, KeyTable, Measures, Template, own_fmus, owner_of, register

__all__ = ["TEMPLATES", "Design", "KeyTable", "Measures", "Template", "own_fmus", "owner_of", "paper", "register"]
