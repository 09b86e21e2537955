# One program per idea. Every example accepts --smoke (a run of seconds) and is registered with
# CTest in that mode, so examples cannot rot.

# example.<test>.smoke: `program ARGN --smoke`
function(wmloco_add_smoke_test test program)
  if(BUILD_TESTING AND WMLOCO_BUILD_TESTS)
    add_test(NAME example.${test}.smoke COMMAND ${program} ${ARGN} --smoke
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(example.${test}.smoke PROPERTIES LABELS "example")
  endif()
endfunction()

function(wmloco_add_example name)
  add_executable(${name} ${name}.cpp ${ARGN})
  target_link_libraries(${name} PRIVATE wmloco_dev)
  if(WMLOCO_NATIVE)  # the programs that train and deploy run where they are built
    target_compile_options(${name} PRIVATE -march=native)
  endif()
  wmloco_add_smoke_test(${name} ${name})
endfunction()

file(GLOB example_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(source ${example_sources})
  get_filename_component(name ${source} NAME_WE)
  wmloco_add_example(${name})
endforeach()
# data parallel under mpirun when MPI is found (include/wmloco/dist/, docs/distributed.md)
if(TARGET wmloco::mpi)
  target_link_libraries(train PRIVATE wmloco::mpi)
  target_compile_definitions(train PRIVATE WMLOCO_HAVE_MPI=1)
endif()
# the named flat-ground configuration's path: blind agent, flat schedule, flat protocol
wmloco_add_smoke_test(train.flat train --config flat)
wmloco_add_smoke_test(train.stairs train --config stairs)
wmloco_add_smoke_test(gym_train.pendulum_fast gym_train --task Pendulum-v1 --config pendulum_fast)
# the shipped walking policy still walks with this code: the flat protocol's bars, in full
if(BUILD_TESTING AND WMLOCO_BUILD_TESTS)
  add_test(NAME example.evaluate.pretrained_g1_flat_ppo
           COMMAND evaluate --pretrained g1_flat_ppo --out pretrained_g1_flat_ppo
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(example.evaluate.pretrained_g1_flat_ppo PROPERTIES LABELS "example"
    PASS_REGULAR_EXPRESSION "flat bars [^\n]*: met")
  # kill -9 at random moments, resume each time: the final weights are an uninterrupted run's
  add_test(NAME example.train.crash_safety
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/crash_safety.sh 3 ${PROJECT_BINARY_DIR} small)
  set_tests_properties(example.train.crash_safety PROPERTIES LABELS "example"
    PASS_REGULAR_EXPRESSION "final weights exact")
  # train runs of seconds: 4 envs × 4 steps, one epoch, a small world model
  set(tiny_run --envs 4 --threads 1 --no-eval --set ppo.steps_per_env=4 --set ppo.mini_batches=2
      --set ppo.learning_epochs=1 --set env.terrain.rows=2 --set rssm.deter=32
      --set rssm.hidden=32)
  list(JOIN tiny_run " " tiny_run)
  # stairs WM-LOCO with depth, started from the blind flat walker: one short iteration
  add_test(NAME example.train.init_from_pretrained
           COMMAND sh -c "rm -rf init_from_run && ./train --config stairs --init-from g1_flat_ppo \
             ${tiny_run} --iterations 1 --run-dir init_from_run"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(example.train.init_from_pretrained PROPERTIES LABELS "example"
    PASS_REGULAR_EXPRESSION "initialised from g1_flat_ppo[^\n]*\n(.|\n)*run directory: init_from_run")
  # a resume continues with the configuration of the last one: an override given to one resume
  # (here the entropy bonus) holds in the next resume without being passed again
  add_test(NAME example.train.resume_keeps_overrides
           COMMAND sh -c "rm -rf resume_overrides && \
             ./train ${tiny_run} --iterations 1 --run-dir resume_overrides && \
             ./train ${tiny_run} --iterations 2 --run-dir resume_overrides --resume \
               --set ppo.entropy_coef=0.25 && \
             ./train ${tiny_run} --iterations 3 --run-dir resume_overrides --resume && \
             grep -x 'ppo.entropy_coef = 0.01' resume_overrides/config.cfg && \
             grep -x 'ppo.entropy_coef = 0.25' resume_overrides/config.resumed.cfg && \
             grep -x 'train.iterations = 3' resume_overrides/config.resumed.cfg"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(example.train.resume_keeps_overrides PROPERTIES LABELS "example")
  # validation reads the model and never changes it: two iterations validated after each give
  # an unvalidated run's weights bit for bit; its rows, and best/ that evaluate reads
  add_test(NAME example.train.validation_leaves_training_exact
           COMMAND sh -c "rm -rf validation_off validation_on && \
             ./train ${tiny_run} --iterations 2 --run-dir validation_off && \
             ./train ${tiny_run} --iterations 2 --run-dir validation_on \
               --set train.validate_every=1 | grep -c '^validation at [12]: Easy [0-9]*/50' | \
               grep -x 2 && \
             cmp validation_off/checkpoint/tensors.bin validation_on/checkpoint/tensors.bin && \
             test $(wc -l < validation_on/validation.csv) -eq 3 && \
             ./evaluate --run-dir validation_on/best --out validation_on/best/eval | \
               grep 'from validation_on/best/checkpoint'"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(example.train.validation_leaves_training_exact PROPERTIES LABELS "example")
  # the shipped depth policies (inference-only) through the paper's protocol, one Easy cell:
  # each still crosses at least half (80 and 86 % here; another build's trajectories differ,
  # but at p = 0.8 fewer than 25 of 50 happen by chance with probability 1e-6 — a broken load,
  # sensor or world-model state does). WM-LOCO's world model acts on posterior draws.
  foreach(method ppo wmloco)
    add_test(NAME example.evaluate.pretrained_g1_stairs_${method}
             COMMAND evaluate --pretrained g1_stairs_${method} --terrain stairs --tier easy
               --out pretrained_g1_stairs_${method}
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(example.evaluate.pretrained_g1_stairs_${method} PROPERTIES
      LABELS "example" PASS_REGULAR_EXPRESSION "stairs / Easy: (2[5-9]|[34][0-9]|50)/50 successes")
  endforeach()
  # the inference-only policy a robot gets, exported from a shipped checkpoint, then deployed
  add_test(NAME example.deploy.export_policy
           COMMAND sh -c "rm -rf exported_policy && ./deploy --pretrained g1_flat_ppo \
             --export-policy exported_policy && ./deploy --run-dir exported_policy --steps 50"
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(example.deploy.export_policy PROPERTIES LABELS "example"
    PASS_REGULAR_EXPRESSION "wrote the inference-only policy[^\n]*\n(.|\n)*weights of exported_policy/checkpoint")
  add_test(NAME example.evaluate.pretrained_unknown_lists_shipped
           COMMAND evaluate --pretrained no_such_policy)
  set_tests_properties(example.evaluate.pretrained_unknown_lists_shipped PROPERTIES
    LABELS "example" PASS_REGULAR_EXPRESSION "not a shipped policy; shipped:[^\n]* g1_flat_ppo")
endif()
# example.export_onnx.parity_<name>: `export_onnx ARGN`, then tools/onnx_check.py on its model
# (onnx's checker, then a numpy replay of the 100 recorded control steps, none of our C++);
# skipped (77) where /usr/bin/python3 or its onnx module is missing
function(wmloco_add_onnx_parity name)
  if(BUILD_TESTING AND WMLOCO_BUILD_TESTS)
    list(JOIN ARGN " " args)
    add_test(NAME example.export_onnx.parity_${name}
             COMMAND sh -c "test -x /usr/bin/python3 || exit 77; \"$<TARGET_FILE:export_onnx>\" \
${args} --out parity_${name}.onnx && \
/usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/onnx_check.py parity_${name}.onnx"
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(example.export_onnx.parity_${name} PROPERTIES LABELS "example"
      SKIP_RETURN_CODE 77)
  endif()
endfunction()
# fresh small networks of both methods, 4 experts so that the gate is in the graph
set(onnx_small --set actor.experts=4 --set actor.expert_hidden=32
    --set agent.proprio_encoder_hidden=32 --set agent.proprio_embed=32)
wmloco_add_onnx_parity(ppo --set method=ppo ${onnx_small})
set(onnx_small_wm --set method=wmloco ${onnx_small} --set rssm.deter=32 --set rssm.hidden=32
    --set rssm.stoch=16 --set rssm.decoder_hidden=32)
# WM-LOCO acting on posterior draws (the default; the recording holds the noise), and on the mean
wmloco_add_onnx_parity(wmloco ${onnx_small_wm})
wmloco_add_onnx_parity(wmloco_mean ${onnx_small_wm} --set agent.sample_latent_when_acting=false)
wmloco_add_onnx_parity(pretrained --pretrained g1_flat_ppo)
include(${CMAKE_CURRENT_SOURCE_DIR}/mujoco.cmake)
