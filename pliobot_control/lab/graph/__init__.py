"""`pliobot-run`: a scenario through the ROS 2 node graph, end to end (the command: `cli`).

Its modules, one idea each:

- `outcome`: the exit statuses and the run's summary (RunSummary).
- `node_params`: a scenario as the nodes' parameters (`load`, `node_parameters`).
- `watchdog`: progress in sim time, and which node a stalled run waits for.
- `domain`: one graph per ROS_DOMAIN_ID (`check_domain`).
- `in_process`: every node in this process on one executor (`run_in_process`).
- `processes`: each node its own process, watched from this one (`run_processes`).
- `cli`: the command line (`main`), its checks and the recording's completion.
"""
