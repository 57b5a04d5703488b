"""What a person sees of a run: the learned model as a graph, the HTML report, the live view.

Files:

- :mod:`.conditions`: the learned model as plain data: each action's learned and true condition,
  feature depths, which features to draw;
- :mod:`.graph`: that model as a Graphviz graph against the world's true conditions
  (``mep library export --out lib.png``), drawn by :mod:`.dot`;
- :mod:`.run_data`: what a run's report shows, gathered from its folder (results.json, bag,
  library);
- :mod:`.messages`: the mep messages a report reads, as plain data;
- :mod:`.page`: the report as one self-contained HTML page (``mep report RUN_DIR``);
- :mod:`.live`: the same page served on 127.0.0.1 while a run trains (``mep run --view``).
"""
