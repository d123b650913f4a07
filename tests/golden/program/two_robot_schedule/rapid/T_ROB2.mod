MODULE T_ROB2
  ! dualweld_sim 0.1.0: scene golden_zhang2012, cell zhang2012
  ! ABB IRC5, RobotWare 6 RAPID with the MultiMove and Arc options
  ! part robot ROB_2; its TCP tGrip is the work frame u, which holds wobjPart of T_ROB1
  ! weld targets within 0.05 mm and 0.1 deg of the planned seam; lengths in mm, angles in deg
  PERS tasks task_list{2} := [["T_ROB1"],["T_ROB2"]];
  VAR syncident sync_start;
  VAR syncident sync_on;
  VAR syncident sync_off;
  CONST speeddata vAir := [500,500,5000,1000];
  PERS tooldata tGrip := [TRUE,[[100,0,410],[0.707106781,0.707106781,0,0]],[1,[0,0,50],[1,0,0,0],0,0,0]];
  CONST speeddata vPart := [2000,500,5000,1000];
  CONST jointtarget j1 := [[165,-65,115,35,25,-55],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget j2 := [[170,-60,120,40,30,-50],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST robtarget p3 := [[581.2988,-259.5565,43.7467],[0.379376707,0.497015005,0.340693285,-0.702123554],[1,0,-1,6],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST robtarget p4 := [[597.6435,-229.1252,40.1499],[0.314452355,0.611386705,0.401395462,-0.60515097],[1,0,-1,6],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST robtarget p5 := [[614.6474,-200.0236,48.5229],[0.239973526,0.707181731,0.449901441,-0.489791179],[1,0,-1,6],[9E9,9E9,9E9,9E9,9E9,9E9]];
  CONST jointtarget j6 := [[165,-65,115,35,25,-55],[9E9,9E9,9E9,9E9,9E9,9E9]];

  PROC main()
    ConfL \On;
    ConfJ \On;
    PathAccLim TRUE \AccMax:=0.0375, TRUE \DecelMax:=0.0375;
    WaitSyncTask sync_start, task_list;
    SyncMoveOn sync_on, task_list;
    MoveAbsJ j1 \ID:=10, vAir \T:=0.1, fine, tGrip;
    MoveAbsJ j2 \ID:=20, vAir \T:=0.2, fine, tGrip;
    MoveL p3 \ID:=30, vPart, fine, tGrip;
    MoveC p4, p5 \ID:=40, vPart, fine, tGrip;
    MoveAbsJ j6 \ID:=50, vAir \T:=0.2, fine, tGrip;
    SyncMoveOff sync_off;
  ENDPROC
ENDMODULE
