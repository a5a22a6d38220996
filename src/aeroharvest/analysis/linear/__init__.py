"""Linear stability: eigenvalues of ``A(U)``, the flutter (Hopf) and divergence speeds.

:mod:`~aeroharvest.analysis.linear.dispatch` holds the entry points (``linear_flutter``,
``linear_flutter_batch``, ``eigenvalue_sweep``, ``divergence_speed``); they choose the state-space
method (:mod:`~aeroharvest.analysis.linear.state_space`, with the compiled Hurwitz scan of
:mod:`~aeroharvest.analysis.linear.hurwitz`) or the frequency-domain one
(:mod:`~aeroharvest.analysis.linear.frequency_domain`). Eigenvalues themselves are in
:mod:`~aeroharvest.analysis.linear.eigenvalues`, divergence in
:mod:`~aeroharvest.analysis.linear.divergence`, the settings and the result in
:mod:`~aeroharvest.analysis.linear.common`.
"""
