"""What people look at.

``meshcat_viewer``  ground truth in a browser (live, attached to a run, or a replay)
``map_png``         a world's top-down map as a PNG
``timeline``        a run record's tracks and timeline as a PNG
"""
