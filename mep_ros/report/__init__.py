"""What a person sees of a run: the learned model as a graph, the HTML report of a run, the live view while it runs."""
