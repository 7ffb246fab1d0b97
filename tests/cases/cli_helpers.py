"""Helpers of the case tests that go through the CLI (imported by the test modules)."""
import numpy as np
from PIL import Image

from tidem import cli


def run(argv, capsys):
    """``tidem ARGV`` in this process: exit code, stdout, stderr."""
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def has_ink(path, dark: int, fraction: float) -> bool:
    """A PNG with more than ``fraction`` of its pixels darker than ``dark`` (a drawn figure)."""
    with Image.open(path) as image:
        return image.format == "PNG" and (np.asarray(image.convert("L")) < dark).mean() > fraction
