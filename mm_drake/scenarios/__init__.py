"""Scenarios: complete closed-loop runs with their stated choices (the paper's Figure 2,
``paper_example``; TIAGo's 6-D counterpart, ``tiago_example``; the run of any other robot,
placed at its start pose, ``default``)."""
