description: "Ours, trot gait (the paper runs it in pace; both are reported): Open-loop right turn: Sl = 2 mm, Sr = 0.2 mm, trot, quintic (paper Fig. 28)"
duration_s: 5.0
controller: {gait: trot, trajectory: quintic, frequency_hz: 40.0}
mission: {mode: open_loop, left_step_m: 0.002, right_step_m: 0.0002}
