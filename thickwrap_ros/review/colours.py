"""A colour per muscle, the same in the Rerun recording and in the RViz markers."""

#: RGB, 0..255, one per muscle in the order of the model file (then repeated).
COLOURS = (
    (220, 50, 50),
    (40, 110, 220),
    (30, 160, 80),
    (230, 140, 20),
    (150, 60, 200),
    (0, 160, 170),
)


def colour(index: int) -> tuple:
    """Return the RGB colour, 0..255, of the muscle at position ``index``."""
    return COLOURS[index % len(COLOURS)]
