"""The repository's tools around the engine: benchmarks and the speed-against-error sweep,
the soak test, the screenshot regression suite, the README's pictures and plots, the view
sphere and the synthetic shapes they measure. They know the checkout's layout (paths.py);
the engine does not."""
