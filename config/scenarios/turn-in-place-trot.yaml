description: "Ours, trot gait (the paper runs it in pace; both are reported): Open-loop in-place turn: Sl = 2 mm, Sr = -2 mm, trot, quintic (paper Figs. 29-30)"
duration_s: 5.0
controller: {gait: trot, trajectory: quintic, frequency_hz: 40.0}
mission: {mode: open_loop, left_step_m: 0.002, right_step_m: -0.002}
