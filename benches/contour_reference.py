"""The Python contouring references for benches/implicit.rs: evaluate f on
the same grid with numpy (the nodes of gputess's Grid over [-8, 8]^2), then
time skimage.measure.find_contours and contourpy on it.

usage: contour_reference.py EXPRESSION RESOLUTION ROUNDS
Prints one line of medians in milliseconds.
"""

import sys
import time

import contourpy
import numpy as np
from skimage import measure

# The benchmark's two expressions in numpy form.
FUNCTIONS = {
    "x^2 + y^2 - 36": lambda x, y: x * x + y * y - 36.0,
    "sin(2 * x) * cos(2 * y) - 0.2": lambda x, y: np.sin(2 * x) * np.cos(2 * y) - 0.2,
}


def main():
    text, resolution, rounds = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    f = FUNCTIONS[text]
    axis = np.linspace(-8.0, 8.0, resolution + 1)
    evaluate, skimage_times, contourpy_times = [], [], []
    lines = 0
    for _ in range(rounds):
        start = time.perf_counter()
        x, y = np.meshgrid(axis, axis)
        z = f(x, y)
        evaluate.append(time.perf_counter() - start)
        start = time.perf_counter()
        contours = measure.find_contours(z, 0.0)
        skimage_times.append(time.perf_counter() - start)
        lines = len(contours)
        start = time.perf_counter()
        generator = contourpy.contour_generator(x, y, z, name="serial")
        generator.lines(0.0)
        contourpy_times.append(time.perf_counter() - start)

    def median(values):
        return sorted(values)[len(values) // 2] * 1e3

    print(
        f"numpy evaluation {median(evaluate):.1f} ms + skimage find_contours {median(skimage_times):.1f} ms "
        f"({lines} contours) | contourpy (serial) {median(contourpy_times):.1f} ms; "
        f"numpy {np.__version__}"
    )


if __name__ == "__main__":
    main()
