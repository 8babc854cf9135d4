"""Labelled side-by-side figures (the seed's "without | with" comparisons)."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw, ImageFont


def side_by_side(images: list[np.ndarray], labels: list[str], gap: int = 8,
                 background=(255, 255, 255)) -> np.ndarray:
    """Place uint8 RGB images left to right with a caption bar above each; returns uint8 RGB."""
    h = max(i.shape[0] for i in images)
    font_px = max(14, h // 22)
    font = ImageFont.load_default(size=font_px)
    bar = int(font_px * 1.8)
    width = sum(i.shape[1] for i in images) + gap * (len(images) + 1)
    canvas = Image.new("RGB", (width, h + bar + gap), background)
    draw = ImageDraw.Draw(canvas)
    x = gap
    for img, label in zip(images, labels, strict=True):
        canvas.paste(Image.fromarray(img), (x, bar))
        tw = draw.textlength(label, font=font)
        draw.text((x + (img.shape[1] - tw) / 2, (bar - font_px) / 2), label, fill=(0, 0, 0),
                  font=font)
        x += img.shape[1] + gap
    return np.asarray(canvas)
