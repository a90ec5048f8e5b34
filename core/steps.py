"""Step generators: long core computations (``toolpath.finishing_steps``,
``layout.paper_layout_steps``) yield between their stages so that a caller (the Blender
operators' modal runs, issue 14) can stop between them; run at once they are drained."""


def run_to_end(steps):
    """Run a step generator to its end; returns what it returns."""
    while True:
        try:
            next(steps)
        except StopIteration as stop:
            return stop.value
