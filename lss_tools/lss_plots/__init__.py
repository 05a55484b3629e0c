"""The paper's figures (``lss plot``).

- :mod:`.sources`: an offline ``FILE.npz`` or a ``lss run`` directory loaded
  into one :class:`~.sources.RunData`;
- :mod:`.figures`: pure functions, data in, :class:`matplotlib.figure.Figure`
  out (Agg, no display, no pyplot state).

matplotlib is imported only by :mod:`.figures`.
"""

from lss_plots.sources import RunData, load_source  # noqa: F401
