"""The localizer: :class:`Localizer`, :class:`Estimate` (with its :class:`Hypothesis` list)
and :func:`kld_sample_bound`.

``Localizer(grid, config)`` runs Monte Carlo localization (amcl's update cycle with sievemcl's
observation models and beam selectors) in the Rust core; ``update`` releases the GIL.
"""

from __future__ import annotations

from sievemcl import _core

Localizer = _core.Localizer
Estimate = _core.Estimate
Hypothesis = _core.Hypothesis
kld_sample_bound = _core.kld_sample_bound

__all__ = ["Estimate", "Hypothesis", "Localizer", "kld_sample_bound"]
