#pragma once
// Everything a plugin needs.
#include <kappa/error.h>
#include <kappa/geometry.h>
#include <kappa/mesh.h>
#include <kappa/plugin.h>
#include <kappa/registry.h>
#include <kappa/term.h>
#include <kappa/variables.h>
