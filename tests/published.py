"""Numbers and texts the project publishes (docs/cosimulation.md, docs/design.md, the CLI's output),
written out once for the tests that pin them."""

# The first line of results.csv as `wmr-cosim run` writes it for the paper case: time, then every
# element's Real outputs in the order of the SSP's elements.
RESULTS_HEADER = ("time,planner.x_r,planner.y_r,planner.v_r,planner.theta_r,planner.e_x,planner.e_y,"
                  "pifc_v.u,pifc_v.r_f,pifc_v.e,pifc_theta.u,pifc_theta.r_f,pifc_theta.e,"
                  "plant.x,plant.y,plant.theta,plant.v,plant.a_v,plant.omega,disturbance.d1,disturbance.d2\n")

# docs/cosimulation.md, "The paper case, measured": value and half its last printed digit (m).
PAPER_CASE = {"final_distance_to_goal": (0.0051, 5e-5), "max_tracking_error": (0.115, 5e-4),
              "rms_tracking_error": (0.074, 5e-4)}

# docs/cosimulation.md: with eps = 0.05 m the tracking error passes 1 m at t = 10.0 s and 10 m at
# t = 18.3 s (the time of the first row beyond), to +-0.1 s: one sample either way.
DIVERGENCE = {1.0: 10.0, 10.0: 18.3}
DIVERGENCE_TOLERANCE = 0.1
