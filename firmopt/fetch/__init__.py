"""Data the paper uses, fetched from its official distributions (``firmopt data fetch ...``).

>>> import firmopt.fetch
>>> firmopt.fetch.fetch_ycb(["006_mustard_bottle"])  # into firmopt.objects.default_ycb_dir()  # doctest: +SKIP

Nothing here is committed to the repository; downloads are resumable and checked against the
sha256 pinned in ``ycb_sources.json`` (see :mod:`firmopt.fetch.download`).
"""

from .download import ChecksumError, DownloadError, download, sha256_of
from .ycb import MANIFEST, Fetched, YCBSource, fetch_ycb, ycb_sources

__all__ = ["fetch_ycb", "ycb_sources", "YCBSource", "Fetched", "MANIFEST", "download", "sha256_of",
           "ChecksumError", "DownloadError"]
