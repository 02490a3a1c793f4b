kappa_add_plugin(fairness SOURCES fairness.cpp TESTS test_fairness.cpp)
