# navenv::train - the training harness every learner program shares: the rollout over an
# EnvStepper, the run folder, the checkpoint schedule, the metrics row, the ranks' names, and
# the runs of navenv-train and navenv-eval. It joins the learner (agent/, which knows no env)
# to the envs (env/, and protocol/ when built), so it is a layer of its own above all three.
add_library(navenv_train
  src/stop.cpp
  src/rollout.cpp
  src/metrics_row.cpp
  src/checkpoints.cpp
  src/run_folder.cpp
  src/ranks.cpp
  src/trainer.cpp
  src/evaluate.cpp
)
add_library(navenv::train ALIAS navenv_train)
target_include_directories(navenv_train PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(navenv_train PUBLIC navenv::agent navenv::env navenv::util
  PRIVATE navenv::options)
if(TARGET navenv::served_stepper)
  target_link_libraries(navenv_train PRIVATE navenv::served_stepper)
  target_compile_definitions(navenv_train PRIVATE NAVENV_HAVE_PROTOCOL=1)
endif()
