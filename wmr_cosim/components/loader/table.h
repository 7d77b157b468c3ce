/*
 * The generated table of one FMU, as both loaders read it: WMR_MODEL_NAME, WMR_GUID (FMI 3.0: the
 * instantiationToken), WMR_REAL_LIBRARY, WMR_LIBPYTHON, WMR_LIBPYTHON_SONAME, WMR_REFUSAL_VR,
 * WMR_START_TIME_VR, WMR_STOP_TIME_VR, and WMR_VARIABLES[] = {name, type, causality} indexed by value reference
 * (written by wmr_cosim.components.loader, named by -DWMR_TABLE).
 */
#ifndef WMR_TABLE_H
#define WMR_TABLE_H

typedef struct { const char *name; char type; char causality; } wmr_variable;
enum { TYPE_REAL = 'R', TYPE_INTEGER = 'I' };
enum { C_INPUT = 'i', C_OUTPUT = 'o', C_PARAMETER = 'p', C_CALCULATED = 'c', C_INDEPENDENT = 't', C_LOCAL = 'l' };
#include WMR_TABLE

#define N_VARIABLES (sizeof WMR_VARIABLES / sizeof WMR_VARIABLES[0])

#endif
