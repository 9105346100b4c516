"""Notebook widgets, as parts (ipywidgets, pythreejs, ipycanvas; the core never imports them).

* ``sketch_widget``: ``ModelSketchWidget``, the thin controller (traits ``view``, ``phase``,
  ``k``) that holds a Model and redraws from it;
* ``pen``: the pen layer (pointer events -> strokes); ``report_panel``: the report as rows,
  the selected row a trait; ``controls``: buttons, fields, the page's words and CSS;
* ``stage``: renderer, cameras, lights, framing; ``layers``: mesh, markers, lines and limit
  glyphs that take arrays; ``sketch_view`` and ``view3d``: the two scenes composed of them;
* ``projection``: camera maths (pixels <-> world mm, quaternions); ``limits``, ``overlays``:
  glyph geometry; ``throttle``: latest-wins redraws.
"""
