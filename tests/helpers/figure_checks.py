"""What the figure tests check of a drawn figure (a helper module, not a test)."""

import itertools
from unittest import mock

from matplotlib.text import Text


def overlapping_texts(fig):
    """Pairs of non-empty texts whose boxes intersect, among those a draw of the figure
    really renders (ticks outside the view are laid out but not drawn)."""
    drawn = []
    draw = Text.draw

    def recording_draw(self, renderer):
        draw(self, renderer)
        if self.get_visible() and self.get_text().strip():
            drawn.append((self.get_text(), self.get_window_extent(renderer)))

    with mock.patch.object(Text, "draw", recording_draw):
        fig.canvas.draw()
    return [(a, b, ba.bounds, bb.bounds) for (a, ba), (b, bb)
            in itertools.combinations(drawn, 2) if ba.overlaps(bb)]
