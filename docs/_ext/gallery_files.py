"""The gallery shows the figures and animations each example writes.

The examples save what they draw into ``$MONOPOD_EXAMPLE_OUT`` (their figures are
matplotlib Figures that pyplot does not hold, and their animations are files). After each
code block this scraper embeds the PNG and GIF files that the block wrote there, in the
order they were written.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

from sphinx_gallery.scrapers import figure_rst

_SEEN: dict[Path, float] = {}


def written_files_scraper(block, block_vars, gallery_conf, **kwargs) -> str:
    """The reST embedding the images the block just wrote (sphinx-gallery's scraper
    interface)."""
    out = Path(os.environ["MONOPOD_EXAMPLE_OUT"])
    written = []
    for path in sorted(out.glob("*"), key=lambda p: p.stat().st_mtime):
        if path.suffix.lower() not in (".png", ".gif"):
            continue
        mtime = path.stat().st_mtime
        if _SEEN.get(path) != mtime:
            _SEEN[path] = mtime
            written.append(path)
    images = []
    for path, image_path in zip(written, block_vars["image_path_iterator"], strict=False):
        target = Path(image_path).with_suffix(path.suffix.lower())
        shutil.copyfile(path, target)
        images.append(str(target))
    return figure_rst(images, gallery_conf["src_dir"])
