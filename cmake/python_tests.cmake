# Python analysis tests (issue 4).  Included from CMakeLists.txt inside
# if(CATKIN_ENABLE_TESTING).  Debian's python3 with python3-rosbag, numpy,
# scipy, matplotlib (scripts/packages.txt).
#
# python_analysis: unit tests on synthetic data with known answers (and
#   synthetic bags written with genpy.dynamic: no generated module needed).
# python_smoke_sweep: two tiny runs of the real tool (D = 10, phi = 0.80, one
#   force below yield and one above, 400 grains, 20 t0; under a second) through scripts/sweep.py,
#   then scripts/analysis/report.py over their bags into the build tree (not
#   docs/validation).  It checks that the pipeline runs end to end and that
#   results.json has every key; the numbers of two tiny runs mean nothing.
#   Two more runs, one step-down and one ramp (drive.schedule), go through the
#   yield-protocol analysis (yield_force_stopping, yield_force_ramp).
add_test(NAME python_analysis
         COMMAND /usr/bin/python3 -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR}/tests/python -v)
# TIMEOUT: a hang guard, not a duration (the suite runs processes: under a minute idle, more on a loaded CI machine)
set_tests_properties(python_analysis PROPERTIES TIMEOUT 900 ENVIRONMENT "MPLBACKEND=Agg")

set(GD_SMOKE_DIR ${CMAKE_CURRENT_BINARY_DIR}/python_smoke)
add_test(NAME python_smoke_sweep
         COMMAND /bin/sh -c "rm -rf '${GD_SMOKE_DIR}' && \
/usr/bin/python3 '${CMAKE_CURRENT_SOURCE_DIR}/scripts/sweep.py' --name smoke --results '${GD_SMOKE_DIR}' \
--sim '$<TARGET_FILE:granular_drag_sim>' --scene '${CMAKE_CURRENT_SOURCE_DIR}/config/paper_phi080.yaml' \
--phi 0.80 --force 0.005 0.05 --D 10 --seeds 1 --time 20 --set grains.n=400 --set output.stress_rate=0.2 --jobs 2 && \
/usr/bin/python3 '${CMAKE_CURRENT_SOURCE_DIR}/scripts/sweep.py' --name smoke_stop --results '${GD_SMOKE_DIR}' \
--sim '$<TARGET_FILE:granular_drag_sim>' --scene '${CMAKE_CURRENT_SOURCE_DIR}/config/paper_phi080.yaml' \
--phi 0.80 --force 0.005 --D 10 --seeds 1 --time 20 --set grains.n=400 --schedule '0:0.06, 10:{F}' --jobs 2 && \
/usr/bin/python3 '${CMAKE_CURRENT_SOURCE_DIR}/scripts/sweep.py' --name smoke_ramp --results '${GD_SMOKE_DIR}' \
--sim '$<TARGET_FILE:granular_drag_sim>' --scene '${CMAKE_CURRENT_SOURCE_DIR}/config/paper_phi080.yaml' \
--phi 0.80 --force 0.06 --D 10 --seeds 1 --time 20 --set grains.n=400 --schedule '0:0, 20:{F}' \
--schedule-shape linear --jobs 2 && \
/usr/bin/python3 '${CMAKE_CURRENT_SOURCE_DIR}/scripts/analysis/report.py' '${GD_SMOKE_DIR}/smoke' \
'${GD_SMOKE_DIR}/smoke_stop' '${GD_SMOKE_DIR}/smoke_ramp' --out '${GD_SMOKE_DIR}/report' --n-boot 20 && \
/usr/bin/python3 -c \"import json,sys; r=json.load(open('${GD_SMOKE_DIR}/report/results.json')); \
k=['yield_force','yield_force_rest','yield_force_stopping','yield_force_ramp','theta0','C_over_eq7','theta0_load',\
'sigma_xy_sim_over_airy','sigma_xx_sim_over_airy','sigma_xy_sim_over_airy_load','dyn_coeff_over_eq3','drop_peak_large']; \
assert r['yield_force_stopping']['0.80']['fraction_moving'], r['yield_force_stopping']; \
assert r['yield_force_ramp']['0.80']['n_seeds'] == 1, r['yield_force_ramp']; \
miss=[x for x in k if x not in r]; assert r['meta']['n_runs']==2, r['meta']; sys.exit('missing %s' % miss if miss else 0)\"")
set_tests_properties(python_smoke_sweep PROPERTIES TIMEOUT 600 ENVIRONMENT "MPLBACKEND=Agg")
