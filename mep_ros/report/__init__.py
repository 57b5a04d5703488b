"""What a person sees of a run: the learned model as a graph, the HTML report, the live view.

Files:

- :mod:`.graph`: the learned model as a Graphviz graph against the world's true conditions
  (``mep library export --out lib.png``);
- :mod:`.run_data`: what a run's report shows, gathered from its folder (results.json, bag,
  library);
- :mod:`.messages`: the mep messages a report reads, as plain data;
- :mod:`.page`: the report as one self-contained HTML page (``mep report RUN_DIR``);
- :mod:`.live`: the same page served on 127.0.0.1 while a run trains (``mep run --view``).
"""
