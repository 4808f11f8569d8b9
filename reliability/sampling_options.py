"""Options shared by the sampling estimators, as one frozen object.

:class:`SamplingOptions` holds what :func:`~reliability.estimate_probability`,
:func:`~reliability.monte_carlo`, :func:`~reliability.monte_carlo_system` and
:func:`~reliability.importance_sampling` have in common: the seed, the sample budget and the
stopping rule, the confidence interval, the design and the chunk size. Each function takes it as
``options=`` or, equivalently, the same names as keywords (not both at once, so that no option
is silently overridden).

:data:`OPTION_RULES` says what each option accepts, once: this class and every front end of
these options (the suspension's :class:`macpherson.analysis.sampling.SamplingOptions`, which
takes the same ``seed``, ``replicates``, ``confidence`` and ``progress`` with these rules and
defaults, its sample count and chunk with those of ``max_samples`` and ``batch_size``)
validate with them; each words its errors its own way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any

import numpy as np

from .designs import check_design
from .exceptions import InputError
from .variables import RngLike

__all__ = ["CI_METHODS", "OPTION_KINDS", "OptionRule", "OPTION_RULES", "SamplingOptions"]

CI_METHODS = ("auto", "normal", "wilson", "clopper-pearson")
"""Confidence-interval methods of a crude Monte Carlo estimate."""


def _is_int(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


#: Kinds of :class:`OptionRule`.
OPTION_KINDS = ("whole", "level", "flag")


@dataclass(frozen=True)
class OptionRule:
    """What one sampling option accepts.

    Attributes:
        kind: ``"whole"``: an integer (not a bool) ``>= low``; ``"level"``: a number (not a
            bool) in (0, 1); ``"flag"``: ``True`` or ``False``.
        low: The least whole number (``"whole"``).
    """

    kind: str
    low: int = 0

    def accepts(self, value: Any) -> bool:
        """Whether ``value`` is valid for the option."""
        if self.kind == "whole":
            return _is_int(value) and value >= self.low
        if self.kind == "level":
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            return ok and 0.0 < value < 1.0
        return isinstance(value, bool)


#: Option name -> what it accepts (``seed``: its integer form; None and a SeedSequence are
#: the generic options' own alternatives to it).
OPTION_RULES: MappingProxyType = MappingProxyType(
    {
        "seed": OptionRule("whole", 0),
        "max_samples": OptionRule("whole", 1),
        "batch_size": OptionRule("whole", 1),
        "min_failures": OptionRule("whole", 0),
        "replicates": OptionRule("whole", 2),
        "confidence": OptionRule("level"),
        "progress": OptionRule("flag"),
    }
)


@dataclass(frozen=True, kw_only=True)
class SamplingOptions:
    """Options of the sampling estimators (frozen, keyword-only, validated).

    Attributes:
        seed: Seed of the run (a non-negative integer or a :class:`numpy.random.SeedSequence`),
            or None to give ``rng=`` to the function instead; one of the two is required.
        max_samples: Sample budget: the run stops when it is spent (``converged=False``).
        target_cov: Stop when the estimator's coefficient of variation is at most this.
        min_failures: Failures required before the ``target_cov`` criterion may stop the run.
        confidence: Two-sided level of the confidence interval, in (0, 1).
        ci_method: ``"auto"`` (Clopper-Pearson below 50 failures or successes, else normal),
            ``"normal"``, ``"wilson"`` or ``"clopper-pearson"``; importance sampling uses the
            normal interval (``"auto"`` or ``"normal"``).
        design: ``"mc"`` (crude, sequential with the ``target_cov`` stop), ``"lhs"`` (Latin
            hypercube) or ``"sobol"`` (scrambled Sobol'): ``replicates`` randomizations of
            ``max_samples // replicates`` points each (:mod:`~reliability.designs`). Only
            :func:`~reliability.monte_carlo` and :func:`~reliability.monte_carlo_system`
            take a design other than ``"mc"``.
        replicates: Randomizations of an ``"lhs"``/``"sobol"`` design (>= 2).
        batch_size: Samples per batch (chunk) of evaluations; the last batch may be smaller.
        progress: Show a tqdm progress bar.

    Raises:
        InputError: On an invalid value (one line naming the option and the value).
    """

    seed: int | np.random.SeedSequence | None = None
    max_samples: int = 10**6
    target_cov: float = 0.05
    min_failures: int = 10
    confidence: float = 0.95
    ci_method: str = "auto"
    design: str = "mc"
    replicates: int = 16
    batch_size: int = 10**4
    progress: bool = False

    def __post_init__(self) -> None:
        rule = OPTION_RULES
        seed = self.seed
        if seed is not None and not (
            isinstance(seed, np.random.SeedSequence) or rule["seed"].accepts(seed)
        ):
            raise InputError(
                f"seed must be a non-negative integer or a SeedSequence, got seed={seed!r}"
            )
        tc = self.target_cov
        if not (isinstance(tc, int | float) and not isinstance(tc, bool) and tc > 0):
            raise InputError(f"target_cov must be > 0, got target_cov={tc!r}")
        if not math.isfinite(tc):
            raise InputError(f"target_cov must be > 0, got target_cov={tc!r}")
        for key in ("max_samples", "batch_size"):
            value = getattr(self, key)
            if not rule[key].accepts(value):
                raise InputError(f"{key} must be an integer >= 1, got {key}={value!r}")
        c = self.confidence
        if not rule["confidence"].accepts(c):
            raise InputError(f"confidence must be in (0, 1), got confidence={c!r}")
        if not rule["min_failures"].accepts(self.min_failures):
            raise InputError(f"min_failures must be an integer >= 0, got {self.min_failures!r}")
        if self.ci_method not in CI_METHODS:
            raise InputError(
                f"ci_method must be one of {CI_METHODS}, got ci_method={self.ci_method!r}"
            )
        check_design(self.design)
        if not rule["replicates"].accepts(self.replicates):
            raise InputError(
                f"replicates must be an integer >= 2, got replicates={self.replicates!r}"
            )
        if not rule["progress"].accepts(self.progress):
            raise InputError(f"progress must be True or False, got progress={self.progress!r}")

    @classmethod
    def merged(
        cls, options: SamplingOptions | None, where: str, **keywords: Any
    ) -> SamplingOptions:
        """``options``, or options from the keywords that are not None (defaults elsewhere).

        Args:
            options: Options given as an object, or None.
            where: Function name for messages.
            **keywords: The same options as keywords (None: not given).

        Raises:
            InputError: If ``options`` and a keyword are both given, or ``options`` is not a
                :class:`SamplingOptions`.
        """
        given = {k: v for k, v in keywords.items() if v is not None}
        if options is None:
            return cls(**given)
        if not isinstance(options, SamplingOptions):
            raise InputError(f"{where}: options must be a SamplingOptions, got {options!r}")
        if given:
            raise InputError(
                f"{where}: give the sampling options either as options=SamplingOptions(...) or "
                f"as keywords, not both (got options and {', '.join(sorted(given))})"
            )
        return options

    def random_source(self, rng: RngLike | None) -> RngLike:
        """The source of randomness of a run: ``rng`` or :attr:`seed`, exactly one of them.

        Raises:
            InputError: If both or neither are given (every result must be reproducible).
        """
        if rng is not None and self.seed is not None:
            raise InputError(
                f"give rng= or SamplingOptions(seed=...), not both (got rng={rng!r}, "
                f"seed={self.seed!r})"
            )
        if rng is None and self.seed is None:
            raise InputError(
                "rng must be a numpy.random.Generator or an integer seed (for reproducibility), "
                "got rng=None and no SamplingOptions(seed=...)"
            )
        return rng if rng is not None else self.seed  # type: ignore[return-value]

    def as_dict(self) -> dict[str, Any]:
        """The options as a plain dict (e.g. for a JSON record)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}
