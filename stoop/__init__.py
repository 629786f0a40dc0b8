"""stoop: Monte Carlo engine for aerial pursuit (Mills et al. 2018, PLoS Comput Biol)."""

from stoop._cache import configure_numba_cache

__version__ = "0.1.0"
NUMBA_CACHE_DIR = configure_numba_cache()
