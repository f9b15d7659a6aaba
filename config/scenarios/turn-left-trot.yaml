description: "Ours, trot gait (the paper runs it in pace; both are reported): Open-loop left turn: Sl = 0.2 mm, Sr = 2 mm, trot, quintic (paper Fig. 28)"
duration_s: 5.0
controller: {gait: trot, trajectory: quintic, frequency_hz: 40.0}
mission: {mode: open_loop, left_step_m: 0.0002, right_step_m: 0.002}
