"""quality.plot draws on its own Agg canvas: the caller's matplotlib backend is left as it was,
and pyplot (global figure state) is never imported."""

import subprocess
import sys
import textwrap


def test_plot_keeps_the_callers_backend(tmp_path):
    out = tmp_path / "q.png"
    code = f"""
        import sys
        import matplotlib
        matplotlib.use("svg")  # the caller's choice, not Agg
        from sjena import quality as q
        fields = dict(scene="s", light=0, light_type="SpotLight", cascades=None, width=8,
                      height=6, truth="point", acne=0.0, leak=0.0, gpu_ms=1.0, scored=1, lit=1,
                      shadowed=0, boundary_pixels=1, misclassified=0, penumbra_pixels=1)
        rows = [q.QualityRow(filter=f, map_size=s, outline_error=e, penumbra_error=e / 2,
                             **fields)
                for f in ("hard", "pcf") for s, e in ((512, 0.4), (2048, 0.1))]
        q.plot({str(out)!r}, rows, "title")
        print(matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules)
    """
    res = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["svg", "False"]
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
