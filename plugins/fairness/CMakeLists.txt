kappa_add_plugin(fairness SOURCES fairness.cpp)
