#!/usr/bin/env bash
# Regenerates us101_sample.csv (CSV export layout) from us101_sample.txt.
set -euo pipefail
cd "$(dirname "$0")"
header="Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,v_Length,v_Width,v_Class,v_Vel,v_Acc,Lane_ID,Preceding,Following,Space_Headway,Time_Headway"
{ echo "$header"; tr -s ' ' ',' < us101_sample.txt; } > us101_sample.csv
