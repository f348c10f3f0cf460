# End-to-end check of examples/vio_replay on streams written by
# examples/vio_export (EuRoC csv, Kalibr yaml, 64-bit ns stamps): the parsers,
# the clock handling and the filter together. Run by CTest as
#   cmake -DEXPORT=<vio_export> -DREPLAY=<vio_replay> -DWORK=<dir> -P check.cmake
#
# Bounds and why:
# - rmse_pos_m < 0.03 and rmse_ori_deg < 0.5 over a 30 s square flight
#   started from ground truth: the in-process 5 s flight test asks < 3 cm /
#   0.5 deg (tests/test_msckf_api.cpp, ShortFlightIsAccurate...), and the
#   paper's whole 12-minute budget is 4.4 cm; a parser that swaps an axis, a
#   quaternion order or the T_cam_imu direction gives metres and degrees.
# - NEES per 3-DoF block < 15: the filter is consistent at ~3 (E5); 15 is
#   far outside any chi-square(3) average over hundreds of frames and flags
#   a covariance read from the wrong block or frame.
# - online time offset within 1.5 ms of the true 8 ms after 30 s, from a
#   camchain that says 0 (the in-process test reaches 30 % of 5 ms in 20 s).
#   An unestimated 8 ms offset costs little here (at ~0.5 m/s, 4 mm), so
#   this case checks the estimate itself, not the accuracy gain.
# - the keyframe window with SLAM landmarks (--keyframe-m, --keyframe-rad,
#   --landmarks) and landmarks with online calibration (the Full + 40
#   landmark filter) on the same exports, to the same bounds; a flag value
#   that is not a number >= 0 exits with status 2.
# - a stream in another simulator's conventions (case 6 below).
cmake_minimum_required(VERSION 3.25)

function(metric out text name)
  string(REGEX MATCH "${name},([^\n]*)" _m "${text}")
  if(NOT _m)
    message(FATAL_ERROR "vio_replay printed no ${name}:\n${text}")
  endif()
  set(${out} "${CMAKE_MATCH_1}" PARENT_SCOPE)
endfunction()

function(less_than value bound what)
  if(NOT value LESS bound)
    message(FATAL_ERROR "${what} = ${value}, bound ${bound}")
  endif()
  message(STATUS "${what} = ${value} (bound ${bound})")
endfunction()

# Replays an export (again) with the given filter flags.
function(replay_again dir replay_args out_var)
  execute_process(COMMAND ${REPLAY} --imu ${dir}/imu0/data.csv --features ${dir}/features.csv
                          --calib ${dir}/camchain.yaml --imu-calib ${dir}/imu.yaml
                          --gt ${dir}/state_groundtruth_estimate0/data.csv --init-from-gt --format csv ${replay_args}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE o ERROR_VARIABLE e)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "vio_replay ${replay_args} failed (${rc}): ${o} ${e}")
  endif()
  if(e MATCHES "rejected")
    message(FATAL_ERROR "vio_replay rejected frames: ${e}")
  endif()
  set(${out_var} "${o}" PARENT_SCOPE)
endfunction()

function(run_case dir export_args replay_args out_var)
  file(REMOVE_RECURSE ${dir})
  execute_process(COMMAND ${EXPORT} --out ${dir} --duration 30 ${export_args}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE o ERROR_VARIABLE e)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "vio_export failed (${rc}): ${o} ${e}")
  endif()
  replay_again(${dir} "${replay_args}" o)
  set(${out_var} "${o}" PARENT_SCOPE)
endfunction()

function(check_accuracy text label)
  check_accuracy_within("${text}" "${label}" 0.03)
endfunction()

function(check_accuracy_within text label pos_bound_m)
  metric(p "${text}" rmse_pos_m)
  metric(a "${text}" rmse_ori_deg)
  metric(np "${text}" nees_pos)
  metric(no "${text}" nees_ori)
  less_than(${p} ${pos_bound_m} "${label} rmse_pos_m")
  less_than(${a} 0.5 "${label} rmse_ori_deg")
  less_than(${np} 15 "${label} nees_pos")
  less_than(${no} 15 "${label} nees_ori")
endfunction()

# 1. clocks agree
run_case(${WORK}/sync "--seed;3" "" out)
check_accuracy("${out}" "synchronised")
# 2. camera clock 6 ms ahead of the IMU's (negative Kalibr timeshift), stated in the camchain
run_case(${WORK}/known_offset "--seed;4;--time-offset-ms;-6" "" out)
check_accuracy("${out}" "known -6 ms offset")
# 3. an 8 ms offset the camchain does not state, estimated online with the extrinsics
run_case(${WORK}/online "--seed;5;--time-offset-ms;8;--written-time-offset-ms;0" "--online-calib" out)
check_accuracy("${out}" "online calibration")
metric(td "${out}" time_offset_s)
if(td LESS 0.0065 OR td GREATER 0.0095)
  message(FATAL_ERROR "online time offset ${td} s, true 0.008 s (bound 1.5 ms)")
endif()
message(STATUS "online time offset = ${td} s (true 0.008)")
# 4. the same flights with the keyframe window and SLAM landmarks
replay_again(${WORK}/sync "--keyframe-m;0.095;--keyframe-rad;0.1;--landmarks" out)
check_accuracy("${out}" "keyframes + landmarks")
replay_again(${WORK}/online "--online-calib;--landmarks" out)
check_accuracy("${out}" "online calibration + landmarks")
# 5. a keyframe threshold that is not a number >= 0
execute_process(COMMAND ${REPLAY} --imu ${WORK}/sync/imu0/data.csv --features ${WORK}/sync/features.csv
                        --calib ${WORK}/sync/camchain.yaml --imu-calib ${WORK}/sync/imu.yaml --keyframe-m -1
                RESULT_VARIABLE rc OUTPUT_VARIABLE o ERROR_VARIABLE e)
if(NOT rc EQUAL 2)
  message(FATAL_ERROR "vio_replay --keyframe-m -1 exited ${rc}, expected 2: ${e}")
endif()
message(STATUS "--keyframe-m -1 rejected: ${e}")
# 6. a stream in another simulator's conventions (OpenVINS' simulator; see
#    vio_export --help): each camera reports the first 250 visible map points,
#    ids return after gaps, a 499.977 Hz IMU whose step is no whole number of
#    ns, every stamp rounded to 1 us on a clock that starts at 0, ground truth
#    at the IMU times. 30 s of a walk are 39 m against the square flight's
#    12 m, so the position bound grows from 3 to 5 cm (0.13 % of the path).
run_case(${WORK}/other_sim
         "--seed;6;--trajectory;walk;--stream;first-visible;--imu-rate-hz;499.977;--stamp-resolution-ns;1000;--start-ns;0"
         "" out)
check_accuracy_within("${out}" "other simulator's conventions" 0.05)
