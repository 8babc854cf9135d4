"""Render every figure in docs/figures, as the docs say each is made.

    python scripts/figures.py                # rewrite docs/figures/*.png
    python scripts/figures.py --out DIR      # write them to DIR instead (tests/test_figures.py)

The figures are deterministic on one renderer (Mesa llvmpipe renders the same bytes every time),
so a committed figure that no longer matches a fresh render means the renderer's output changed:
run this and commit the result (tests/test_figures.py says when).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"


def compare(scene: str, toggle: str, size: tuple[int, int] = (960, 540)) -> np.ndarray:
    """`sjena compare SCENE --toggle TOGGLE --size 960x540`: off | on, labelled."""
    from sjena import load_scene
    from sjena.cli.common import renderer_for
    from sjena.cli.main import _compare

    return _compare(renderer_for(None), load_scene(scene), toggle, size)


def brick_textures(size: int = 320, seed: int = 7, depth: float = 0.03) -> np.ndarray:
    """`brick_height`, its GL normal map and `brick_color`, side by side (docs/normal_mapping.md,
    "The procedural brick wall")."""
    from sjena.render.figures import side_by_side
    from sjena.textures.procedural import brick_color, brick_height, normal_map_from_height

    height = brick_height(size, seed=seed)
    grey = np.round(np.clip(height, 0.0, 1.0) * 255.0).astype(np.uint8)
    normal = normal_map_from_height(height, depth=depth, convention="gl")
    return side_by_side(
        [np.repeat(grey[..., None], 3, axis=2), normal, brick_color(size, seed=seed)],
        ["brick_height (0 mortar, ~1 face)", "normal map, GL (+v in green)",
         "brick_color (sRGB)"])


#: file name -> what draws it
MAKERS: dict[str, Callable[[], np.ndarray]] = {
    "cubes_normal_map_compare.png": lambda: compare("cubes", "normal-map"),
    "shadows_shadows_compare.png": lambda: compare("shadows", "shadows"),
    "brick_textures.png": brick_textures,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=FIGURES, help="folder (default docs/figures)")
    args = parser.parse_args(argv)
    from sjena.render.output import save

    args.out.mkdir(parents=True, exist_ok=True)
    for name, make in MAKERS.items():
        save(args.out / name, make())
        print(f"wrote {args.out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
