# Training-harness tests: one executable per *.test.cpp (test_train_<stem>, ctest train.<stem>,
# label train). The programs end to end are tests/agent's train_eval_smoke and mpi tests.
navenv_add_tests(train navenv::train)
