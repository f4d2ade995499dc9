"""SAC controllers: training with periodic evaluation, background runs, learning curves."""
