"""Monte Carlo of the closed-loop missions: a decision maker chosen by method name, runner tasks, metrics."""
